// hash: content hashes recorded in reports and EXR headers (XXH3-128, Debian's libxxhash).
#pragma once

#include <cstddef>
#include <filesystem>
#include <string>

namespace kiln {

// "xxh3-128:<32 hex digits>" of a file's bytes; throws Failure(ErrorCode::input) when unreadable.
std::string hash_file(const std::filesystem::path& path);
// The same for bytes in memory.
std::string hash_bytes(const void* data, std::size_t size);

}  // namespace kiln
