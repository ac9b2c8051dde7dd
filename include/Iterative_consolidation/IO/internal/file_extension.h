// Copyright (c) 2026 The Iterative Consolidation authors.
// SPDX-License-Identifier: GPL-3.0-or-later
//
// The file extension that selects a format, shared by the readers and the writers.
#ifndef ICON_IO_INTERNAL_FILE_EXTENSION_H
#define ICON_IO_INTERNAL_FILE_EXTENSION_H

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <string>

namespace ICon {
namespace IO {
namespace internal {

/// The extension of `path`, dot included, in lower case ("scan.PLY" -> ".ply"; none -> "").
inline std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return ext;
}

}  // namespace internal
}  // namespace IO
}  // namespace ICon

#endif  // ICON_IO_INTERNAL_FILE_EXTENSION_H
