#pragma once
// Writing result files (plots, traces, exports) so that a failure leaves
// nothing half-written and nothing is destroyed:
// - a regular file (or none yet) is replaced atomically: the text goes to a
//   temporary file beside it, which is renamed over it only when complete;
// - a symbolic link is followed, and its target replaced so;
// - anything else that exists (a device such as /dev/null or /dev/stdout, a
//   FIFO, a socket) is written to in place, never replaced;
// - a directory is an error.

#include <string>

namespace adaptune::report {

/// Writes `text` to `path` as above. Throws std::runtime_error naming the path
/// on failure; the destination is then as it was.
void WriteFileAtomically(const std::string& path, const std::string& text);
/// Throws std::invalid_argument naming the option and path when the path is a
/// directory, its folder does not exist, or it cannot be written.
void CheckWritable(const std::string& path, const std::string& option);

}  // namespace adaptune::report
