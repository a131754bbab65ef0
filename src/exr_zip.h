// exr_zip: OpenEXR's zip and zips chunk encoding (the file format's, as OpenEXR defines it), shared by
// the writer (src/exr_writer.cpp) and the reader (src/exr_reader.cpp), and the workers both run it on.
// A chunk's bytes are reordered, the even-indexed ones first, then the odd-indexed ones; each byte but
// the first is replaced by its difference to the one before plus 128, modulo 256; the result is
// compressed as a zlib stream (here by libdeflate). A chunk whose stream would not be smaller than its
// bytes is stored as they are: readers take a chunk of its unpacked size as uncompressed.
#pragma once

#include <cstddef>
#include <thread>
#include <vector>

struct libdeflate_decompressor;

namespace kiln {

// The reorder and the differences of `n` bytes, `in` to `out` (distinct buffers).
void zip_predict(const unsigned char* in, std::size_t n, unsigned char* out);

// A chunk's `size` pixel bytes into `out` from what the file stores (`stored_size` bytes: a zlib
// stream, or the bytes themselves when it is `size`); `scratch` holds `size` bytes. False when the
// stream is not that.
bool zip_unpack(libdeflate_decompressor* d, const void* stored, std::size_t stored_size, unsigned char* scratch,
                unsigned char* out, std::size_t size);

// The same for an RLE chunk (OpenEXR's run-length code in place of the zlib stream, the same reorder and
// differences). False unless the runs give exactly `size` bytes.
bool rle_unpack(const void* stored, std::size_t stored_size, unsigned char* scratch, unsigned char* out,
                std::size_t size);

// How many threads compress or decompress a batch of chunks: the machine's, 1..16.
std::size_t zip_threads();

// work(t) for t in [0, threads), t = 0 on the calling thread; returns when all are done. `work` must not
// throw (allocate before).
template <class Work>
void run_on_threads(std::size_t threads, const Work& work) {
  {
    std::vector<std::jthread> helpers;
    helpers.reserve(threads > 0 ? threads - 1 : 0);
    for (std::size_t t = 1; t < threads; ++t) helpers.emplace_back(work, t);
    work(std::size_t(0));
  }
}

}  // namespace kiln
