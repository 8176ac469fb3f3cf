// `mapfuse certs --out DIR --robots 1,2,...`: a deployment's CA and certificates for the server
// and each robot (mutual TLS, docs/distributed.md "Security"). Robots can be added later by
// running it again on the same folder: the CA is kept.
#include <iostream>

#include "cli.hpp"
#include "mapfuse/net/credentials.hpp"

namespace mapfuse::cli {

void add_certs_command(CLI::App& app, Context& /*ctx*/) {
  struct Args {
    std::string out;
    std::vector<int> robots;
    int days = 825;
  };
  auto a = std::make_shared<Args>();
  auto* cmd = app.add_subcommand(
      "certs", "Create a deployment CA and certificates for the server and each robot");
  cmd->add_option("--out,-o", a->out, "Folder for ca.pem, server.pem, robot-<id>.pem and keys")
      ->required();
  cmd->add_option("--robots", a->robots, "Robot ids, comma separated (1,2,3)")
      ->required()
      ->delimiter(',');
  cmd->add_option("--days", a->days, "Validity in days")->capture_default_str();
  cmd->callback([a] {
    for (const auto& f : net::createDeploymentCertificates(a->out, a->robots, a->days))
      std::cout << f << "\n";
    std::cout << "keep ca.key offline; give each robot ca.pem and its own robot-<id>.pem/.key\n";
  });
}

}  // namespace mapfuse::cli
