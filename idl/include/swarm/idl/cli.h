#pragma once
// The command-line options every DDS process of a run shares (header-only; the executables
// link CLI11).

#include <CLI/CLI.hpp>
#include <string>

#include "swarm/idl/participant.h"

namespace swarm::idl {

/// Adds --domain, the world server's address (`address_flag`, e.g. "--discovery" for clients,
/// "--listen" for the world itself), --discovery-port, --lease and --security to `app`.
inline void add_dds_options(CLI::App& app, DdsOptions& dds, const std::string& address_flag,
                            const std::string& address_help) {
  app.add_option("--domain", dds.domain_id, "DDS domain id")
      ->capture_default_str()
      ->check(CLI::Range(0, kMaxDomainId));
  app.add_option(address_flag, dds.discovery_host, address_help)->capture_default_str();
  app.add_option("--discovery-port", dds.discovery_port,
                 "World server discovery port (default 17400 + domain)");
  app.add_option("--lease", dds.lease_s, "Participant lease in seconds")->capture_default_str();
  app.add_option("--security", dds.security_dir,
                 "DDS Security: the credentials directory of deploy/make_security.sh (every "
                 "process of the run needs it; deploy/README.md)");
}

}  // namespace swarm::idl
