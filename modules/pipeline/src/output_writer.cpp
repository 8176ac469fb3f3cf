#include "mapfuse/pipeline/output_writer.hpp"

#include <exception>
#include <filesystem>

#include "mapfuse/core/error.hpp"
#include "mapfuse/core/log.hpp"
#include "mapfuse/eval/report.hpp"

namespace mapfuse {
namespace fs = std::filesystem;

OutputWriter::OutputWriter(std::string out_dir) : dir_(std::move(out_dir)) {
  std::error_code ec;
  fs::create_directories(dir_, ec);
  if (!fs::is_directory(dir_))
    throw IoError("cannot create output folder '" + dir_ + "'" + (ec ? ": " + ec.message() : ""));
}

std::string OutputWriter::path(const std::string& file) const {
  return (fs::path(dir_) / file).string();
}

bool OutputWriter::write(const std::string& name, const std::string& file,
                         const std::function<void(const std::string& path)>& write) {
  const std::string p = path(file);
  try {
    write(p);
  } catch (const std::exception& e) {
    logger().error("output {} ({}) not written: {}", name, p, e.what());
    failures_[name] = e.what();
    return false;
  }
  files_.push_back(p);
  return true;
}

void OutputWriter::writeReport(nlohmann::json& report) {
  const std::string p = path("report.json");
  nlohmann::json outputs = files_;
  outputs.push_back(p);
  report["outputs"] = outputs;
  report["outputs_failed"] = failures_;
  eval::writeJsonAtomically(p, report);
  files_.push_back(p);
}

}  // namespace mapfuse
