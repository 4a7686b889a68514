#pragma once
// Reading a whole file in tests.

#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>

namespace swarm_test {

/// The whole content of file `p` ("" when it cannot be read).
inline std::string slurp(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

}  // namespace swarm_test
