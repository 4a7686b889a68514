#pragma once
// The layout of a DDS Security credentials directory (deploy/make_security.sh). Header-only and
// free of Fast DDS, so `swarm launch` can check one before it starts anything.

#include <unistd.h>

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

/// The problems with `identity`'s credentials in `dir` (files missing or unreadable), one a
/// line; empty if every file is there.
inline std::string security_problems(const std::string& dir, const std::string& identity) {
  const SecurityFiles f = security_files(dir, identity);
  std::string problems;
  for (const std::string& path :
       {f.ca, f.certificate, f.private_key, f.governance, f.permissions}) {
    if (::access(path.c_str(), R_OK) != 0) problems += "cannot read " + path + "\n";
  }
  return problems;
}

}  // namespace swarm::idl
