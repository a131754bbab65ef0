// hash: XXH3-128 content hashes, streamed so large inputs need no extra memory.
#include "hash.h"

#include <xxhash.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <memory>
#include <vector>

#include "failure.h"

namespace kiln {
namespace {

std::string format_hash(XXH128_hash_t h) {
  char text[64];
  std::snprintf(text, sizeof text, "xxh3-128:%016llx%016llx", static_cast<unsigned long long>(h.high64),
                static_cast<unsigned long long>(h.low64));
  return text;
}

}  // namespace

std::string hash_file(const std::filesystem::path& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> file(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!file) fail(ErrorCode::input, path.string(), std::string("cannot be read (") + std::strerror(errno) + ")");
  std::unique_ptr<XXH3_state_t, XXH_errorcode (*)(XXH3_state_t*)> state(XXH3_createState(), XXH3_freeState);
  XXH3_128bits_reset(state.get());
  std::vector<char> buffer(1 << 20);
  for (;;) {
    std::size_t n = std::fread(buffer.data(), 1, buffer.size(), file.get());
    if (n > 0) XXH3_128bits_update(state.get(), buffer.data(), n);
    if (n < buffer.size()) {
      if (std::ferror(file.get()))
        fail(ErrorCode::input, path.string(), std::string("reading failed (") + std::strerror(errno) + ")");
      break;
    }
  }
  return format_hash(XXH3_128bits_digest(state.get()));
}

std::string hash_bytes(const void* data, std::size_t size) { return format_hash(XXH3_128bits(data, size)); }

}  // namespace kiln
