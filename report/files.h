#pragma once
// Writing result files so that a failure leaves nothing half-written: the text
// goes to a temporary file beside the target, which is renamed over it only
// when complete.

#include <string>

namespace adaptune::report {

/// Writes `text` to `path` atomically. Throws std::runtime_error naming the
/// path on failure.
void WriteFileAtomically(const std::string& path, const std::string& text);
/// Throws std::invalid_argument naming the path when its folder does not exist
/// or is not writable.
void CheckWritable(const std::string& path, const std::string& option);

}  // namespace adaptune::report
