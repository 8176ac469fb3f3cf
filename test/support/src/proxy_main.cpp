// `mapfuse_test_proxy --target HOST:PORT [--listen PORT] [--latency-ms N] [--jitter-ms N]
//                    [--kbps N] [--burst-bytes N] [--outage START:END[:refuse|blackhole]]...
//                    [--seed N] [--duration-s S]`
// The fault proxy of the tests (mapfuse/test/fault_proxy.hpp) for scripts and benchmarks: prints
// "listening on port P", forwards until SIGINT/SIGTERM or --duration-s, then prints what it did.
// Loopback only: it listens on 127.0.0.1 and refuses a target that is not a loopback address.
#include <csignal>
#include <cstdlib>
#include <iostream>
#include <string>
#include <thread>

#include "mapfuse/test/fault_proxy.hpp"

namespace {

volatile std::sig_atomic_t g_stop = 0;
extern "C" void onSignal(int) {
  g_stop = 1;
}

int usage(const std::string& why) {
  std::cerr << "mapfuse_test_proxy: " << why
            << "\nusage: mapfuse_test_proxy --target HOST:PORT [--listen PORT] [--latency-ms N] "
               "[--jitter-ms N] [--kbps N] [--burst-bytes N] [--outage START:END[:refuse|"
               "blackhole]]... [--seed N] [--duration-s S]\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  mapfuse::test::FaultProxyOptions o;
  double duration_s = 0;
  try {
    for (int i = 1; i < argc; ++i) {
      const std::string flag = argv[i];
      if (i + 1 >= argc) return usage(flag + " needs a value");
      const std::string value = argv[++i];
      if (flag == "--target") {
        const auto colon = value.rfind(':');
        if (colon == std::string::npos) return usage("--target is HOST:PORT");
        o.target_host = value.substr(0, colon);
        o.target_port = std::stoi(value.substr(colon + 1));
      } else if (flag == "--listen") {
        o.listen_port = std::stoi(value);
      } else if (flag == "--latency-ms") {
        o.latency_s = std::stod(value) / 1e3;
      } else if (flag == "--jitter-ms") {
        o.jitter_s = std::stod(value) / 1e3;
      } else if (flag == "--kbps") {
        o.bytes_per_s = std::stod(value) * 1000.0 / 8.0;  // kilobits per second
      } else if (flag == "--burst-bytes") {
        o.burst_bytes = std::stod(value);
      } else if (flag == "--outage") {
        o.outages.push_back(mapfuse::test::parseOutage(value));
      } else if (flag == "--seed") {
        o.seed = static_cast<unsigned>(std::stoul(value));
      } else if (flag == "--duration-s") {
        duration_s = std::stod(value);
      } else {
        return usage("unknown option " + flag);
      }
    }
    if (const std::string why = o.validate(); !why.empty()) return usage(why);
    mapfuse::test::FaultProxy proxy(o);
    std::signal(SIGINT, onSignal);
    std::signal(SIGTERM, onSignal);
    std::cout << "listening on port " << proxy.port() << std::endl;
    const auto start = std::chrono::steady_clock::now();
    while (!g_stop && (duration_s <= 0 || std::chrono::steady_clock::now() - start <
                                              std::chrono::duration<double>(duration_s)))
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    std::cout << "forwarded " << proxy.forwarded() << " connections, refused " << proxy.refused()
              << ", cut " << proxy.cut() << ", " << proxy.bytes() << " bytes" << std::endl;
  } catch (const std::exception& e) {
    std::cerr << "mapfuse_test_proxy: " << e.what() << "\n";
    return 1;
  }
  return 0;
}
