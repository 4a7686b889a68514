#pragma once
// What is wrong with a participant's DDS Security credentials, found before Fast DDS is given
// them: Fast DDS 2.9 refuses bad credentials with an empty "SECURITY Error []" line, so every
// process (idl::DdsNode) and `swarm launch` check them first, with OpenSSL's library, and say
// which file is wrong and why. Free of Fast DDS.

#include <ctime>
#include <string>

namespace swarm::idl {

/// The problems with `identity`'s credentials in `dir` (security_files.h), one a line, each
/// naming its file and why; empty if Fast DDS would take them. Checked as Fast DDS checks them:
/// - every file is there and readable (if one is not, only that is reported);
/// - ca.pem is a certificate valid at `now`;
/// - NAME.pem is a certificate valid at `now` and issued by ca.pem's CA;
/// - NAME.key is NAME.pem's private key;
/// - governance.p7s and permissions_NAME.p7s are S/MIME documents signed by ca.pem's CA, and
///   unaltered since;
/// - the permissions' grant for NAME.pem's subject is valid at `now` (its <validity>).
std::string security_problems(const std::string& dir, const std::string& identity,
                              std::time_t now = std::time(nullptr));

}  // namespace swarm::idl
