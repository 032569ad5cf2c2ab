#pragma once
#include <string>

namespace nfoc {

/// Writes @p contents to @p path through a temporary file and a rename, so an interrupted run
/// never leaves a half-written file. @throws InputError(field, ...) when the path is unwritable.
void WriteFileAtomically(const std::string& path, const std::string& contents,
                         const std::string& field);

}  // namespace nfoc
