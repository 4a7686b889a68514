#pragma once
// The layout of a DDS Security credentials directory (deploy/make_security.sh). Header-only and
// free of Fast DDS.

#include <filesystem>
#include <string>
#include <system_error>

namespace swarm::idl {

/// The credential files of one participant's identity ("world", "bridge", "agent_<k>") in a
/// make_security.sh directory, as absolute paths.
struct SecurityFiles {
  std::string ca;           ///< the CA certificate (identity and permissions CA), ca.pem
  std::string certificate;  ///< the identity's certificate, NAME.pem
  std::string private_key;  ///< its private key, NAME.key
  std::string governance;   ///< the signed domain governance, governance.p7s
  std::string permissions;  ///< the identity's signed permissions, permissions_NAME.p7s
};

/// The files of `identity` in `dir`.
inline SecurityFiles security_files(const std::string& dir, const std::string& identity) {
  std::error_code ec;
  std::filesystem::path d = std::filesystem::absolute(dir, ec);
  if (ec) d = dir;
  const auto at = [&](const std::string& name) { return (d / name).string(); };
  return {at("ca.pem"), at(identity + ".pem"), at(identity + ".key"), at("governance.p7s"),
          at("permissions_" + identity + ".p7s")};
}

// What is wrong with them: security_check.h.

}  // namespace swarm::idl
