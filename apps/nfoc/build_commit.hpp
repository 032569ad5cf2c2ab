#pragma once

namespace nfoc::cli {

/// The git commit this executable was built from: a short hash, with "+dirty" when tracked files
/// had changes at build time, or "unknown" when the tree was not a git checkout. Written at every
/// build (cmake/build_commit.cmake), unlike nfoc::kVersion, which changes only with a release.
const char* BuildCommit();

}  // namespace nfoc::cli
