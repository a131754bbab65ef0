// file_names: a path's extension in ASCII lower case, the one spelling every format test compares
// (".EXR" and ".exr" name the same format, whatever the locale).
#pragma once

#include <filesystem>
#include <string>

namespace kiln {

inline std::string lower_extension(const std::filesystem::path& p) {
  std::string e = p.extension().string();
  for (char& c : e)
    if (c >= 'A' && c <= 'Z') c = char(c - 'A' + 'a');
  return e;
}

}  // namespace kiln
