#include "nfoc/io/csv.hpp"

#include <cstdio>
#include <fstream>

#include <fmt/format.h>
#include <unistd.h>

#include "nfoc/error.hpp"

namespace nfoc {

void WriteFileAtomically(const std::string& path, const std::string& contents,
                         const std::string& field) {
  const std::string tmp = fmt::format("{}.tmp.{}", path, static_cast<long>(::getpid()));
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) throw InputError(field, fmt::format("cannot write '{}'", path));
    out << contents;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      throw InputError(field, fmt::format("failed writing '{}'", path));
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    std::remove(tmp.c_str());
    throw InputError(field, fmt::format("cannot move the finished file to '{}'", path));
  }
}

}  // namespace nfoc
