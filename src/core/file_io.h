#pragma once
// Whole-file reads and atomic writes. Every output the project writes goes through
// write_file_atomically, so an interrupted or failed write never leaves a half-written file in
// place of what the user had.

#include "core/result.h"

#include <string>
#include <string_view>

namespace decouple {

/// The bytes of the file at `path`. Error names the path and the system's reason.
Result<std::string> read_file(const std::string& path);

/// Writes `content` to a temporary file beside `path` (same folder, so the rename cannot cross
/// file systems), flushes it to disk, then renames it over `path`. On any failure the temporary
/// file is removed and `path` is untouched.
Status write_file_atomically(const std::string& path, std::string_view content);

}  // namespace decouple
