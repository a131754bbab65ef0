// exr_reader: OpenEXR images as data through the OpenEXR library (scanline or tiled, the first part,
// its top level), channels in OpenImageIO 2.4's order so that `--height-channel first` and error
// messages list them as they did when OpenImageIO read EXR for kiln. Uncompressed, RLE, zip and zips
// scanlines are read as their line blocks (OpenEXR's rawPixelData), zip blocks decompressed here by
// libdeflate on every core, each block checked to hold exactly its lines (OpenEXR 3.1's readPixels
// takes a short uncompressed or RLE block and fills the rest of its lines from memory it never wrote);
// the rest through OpenEXR's readPixels.
#include <ImfChannelList.h>
#include <ImfFloatAttribute.h>
#include <ImfFrameBuffer.h>
#include <ImfHeader.h>
#include <ImfInputFile.h>
#include <ImfIntAttribute.h>
#include <ImfPartType.h>
#include <ImfStringAttribute.h>
#include <ImfThreading.h>
#include <Imath/half.h>
#include <libdeflate.h>
#include <openexr.h>

#include <algorithm>
#include <bit>
#include <cctype>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <vector>

#include "exr_writer.h"
#include "exr_zip.h"
#include "failure.h"
#include "image_read.h"

namespace kiln {
namespace {

namespace fs = std::filesystem;

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && std::equal(a.begin(), a.end(), b.begin(), [](char x, char y) {
           return std::tolower(static_cast<unsigned char>(x)) == std::tolower(static_cast<unsigned char>(y));
         });
}

struct ChannelOrder {
  std::string name;
  std::string layer;   // up to and including the last '.', or empty
  std::string suffix;  // after the last '.'
  int special = 10000;
};

int special_index(std::string_view suffix, bool xyz) {
  // The priorities OpenImageIO 2.4's OpenEXR reader gives reserved names (its query_channels): R G B
  // first, then Y, A, Z; a layer with X and Y or Z puts X Y Z right after R G B.
  static const char* usual[] = {"R", "Red", "G", "Green", "B", "Blue", "Y", "real", "imag", "A", "Alpha",
                                "AR", "RA", "AG", "GA", "AB", "BA", "Z", "Depth", "Zback"};
  static const char* positions[] = {"R", "Red", "G", "Green", "B", "Blue", "X", "Y", "Z", "real", "imag",
                                    "A", "Alpha", "AR", "RA", "AG", "GA", "AB", "BA", "Depth", "Zback"};
  if (xyz) {
    for (int i = 0; i < int(std::size(positions)); ++i)
      if (iequals(suffix, positions[i])) return i;
  } else {
    for (int i = 0; i < int(std::size(usual)); ++i)
      if (iequals(suffix, usual[i])) return i;
  }
  return 10000;
}

// `names` (OpenEXR's order: sorted by name) in the order OpenImageIO 2.4 presents them: grouped by layer,
// within a layer by reserved-name priority, then by name.
std::vector<std::string> oiio_channel_order(const std::vector<std::string>& names) {
  std::vector<ChannelOrder> order;
  for (const std::string& n : names) {
    ChannelOrder c;
    c.name = n;
    const std::size_t dot = n.find_last_of('.');
    c.layer = dot == std::string::npos ? "" : n.substr(0, dot + 1);
    c.suffix = dot == std::string::npos ? n : n.substr(dot + 1);
    order.push_back(std::move(c));
  }
  std::stable_sort(order.begin(), order.end(), [](const ChannelOrder& a, const ChannelOrder& b) { return a.layer < b.layer; });
  for (auto begin = order.begin(); begin != order.end();) {
    auto end = std::find_if(begin, order.end(), [&](const ChannelOrder& c) { return c.layer != begin->layer; });
    auto has = [&](const char* s) { return std::any_of(begin, end, [&](const ChannelOrder& c) { return iequals(c.suffix, s); }); };
    const bool xyz = has("X") && (has("Y") || has("Z"));
    for (auto c = begin; c != end; ++c) c->special = special_index(c->suffix, xyz);
    std::sort(begin, end, [](const ChannelOrder& a, const ChannelOrder& b) {
      return a.special != b.special ? a.special < b.special : a.suffix < b.suffix;
    });
    begin = end;
  }
  std::vector<std::string> out;
  for (const ChannelOrder& c : order) out.push_back(c.name);
  return out;
}

const char* type_name(Imf::PixelType t) {
  switch (t) {
    case Imf::UINT: return "uint";
    case Imf::HALF: return "half";
    case Imf::FLOAT: return "float";
    default: return "unknown";
  }
}

// How many times a compression can expand the bytes a file stores, at most: deflate's 1032 (zip, zips,
// piz's Huffman code with its runs is below it; pxr24 packs 32-bit floats into 24 bits before deflate),
// RLE's 64 (a 2-byte run of 128), B44's 32 / 3 (a flat 4x4 block in 3 bytes); 0: not bounded here
// (DWAA, DWAB).
double max_expansion(Imf::Compression c) {
  switch (c) {
    case Imf::NO_COMPRESSION: return 1.0;
    case Imf::RLE_COMPRESSION: return 64.0;
    case Imf::ZIPS_COMPRESSION:
    case Imf::ZIP_COMPRESSION:
    case Imf::PIZ_COMPRESSION: return 1032.0;
    case Imf::PXR24_COMPRESSION: return 1032.0 * 4.0 / 3.0;
    case Imf::B44_COMPRESSION:
    case Imf::B44A_COMPRESSION: return 32.0 / 3.0;
    default: return 0.0;
  }
}

// Decompressors and scratch, one set a thread.
struct Unzipper {
  libdeflate_decompressor* decompressor = libdeflate_alloc_decompressor();
  std::vector<unsigned char> scratch;
  Unzipper() {
    if (!decompressor) throw std::bad_alloc();
  }
  Unzipper(const Unzipper&) = delete;
  Unzipper& operator=(const Unzipper&) = delete;
  ~Unzipper() { libdeflate_free_decompressor(decompressor); }
};

// OpenEXR's message without its sentences that name the file (kiln's message names it first), each
// sentence once: 'Error reading pixel data from image file "a.exr". Error reading pixel data from image
// file "a.exr". Early end of file: read 6 out of 64 requested bytes.' -> 'Early end of file: read 6 out
// of 64 requested bytes'.
std::string openexr_reason(const std::string& text, const std::string& file) {
  // The quoted name first becomes one mark, so that a ". " inside the name splits no sentence.
  const std::string quoted = "\"" + file + "\"", mark = "\x01";
  std::string what = text;
  for (std::size_t at = what.find(quoted); at != std::string::npos; at = what.find(quoted, at + mark.size()))
    what.replace(at, quoted.size(), mark);
  std::vector<std::string> kept;
  std::size_t start = 0;
  while (start < what.size()) {
    std::size_t end = what.find(". ", start);
    if (end == std::string::npos) end = what.size();
    std::string sentence = what.substr(start, end - start);
    while (!sentence.empty() && (sentence.back() == '.' || sentence.back() == ' ')) sentence.pop_back();
    if (!sentence.empty() && sentence.find(mark) == std::string::npos &&
        std::find(kept.begin(), kept.end(), sentence) == kept.end())
      kept.push_back(sentence);
    start = end + 2;
  }
  std::string reason;
  for (const std::string& k : kept) reason += (reason.empty() ? "" : "; ") + k;
  return reason.empty() ? text : reason;
}

// Whether the file begins with OpenEXR's magic number, 20000630 little-endian.
bool has_openexr_magic(const fs::path& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) return false;
  unsigned char magic[4] = {};
  const bool read = std::fread(magic, 1, 4, f) == 4;
  std::fclose(f);
  return read && magic[0] == 0x76 && magic[1] == 0x2f && magic[2] == 0x31 && magic[3] == 0x01;
}

// Why an EXR that OpenEXR could not open failed, when its header reads but the file ends before the
// offset table its size needs (8 bytes a block): "is truncated: ...", naming the size it declares, rather
// than OpenEXR's "Early end of file"; empty otherwise. OpenEXRCore reads the header alone.
std::string truncated_offset_table(const fs::path& path) {
  exr_context_initializer_t init = EXR_DEFAULT_CONTEXT_INITIALIZER;
  init.error_handler_fn = [](exr_const_context_t, exr_result_t, const char*) {};  // silent: a diagnosis only
  exr_context_t context = nullptr;
  std::string why;
  if (exr_start_read(&context, path.c_str(), &init) == EXR_ERR_SUCCESS) {
    int parts = 0, chunks = 0;
    exr_attr_box2i_t window{};
    std::error_code error;
    const std::uintmax_t bytes = fs::file_size(path, error);
    if (!error && exr_get_count(context, &parts) == EXR_ERR_SUCCESS && parts == 1 &&
        exr_get_data_window(context, 0, &window) == EXR_ERR_SUCCESS &&
        exr_get_chunk_count(context, 0, &chunks) == EXR_ERR_SUCCESS && double(chunks) * 8.0 > double(bytes))
      why = "is truncated: it declares " + std::to_string(std::int64_t(window.max.x) - window.min.x + 1) + "x" +
            std::to_string(std::int64_t(window.max.y) - window.min.y + 1) + " pixels in " + std::to_string(chunks) +
            " blocks, whose offset table alone needs " + std::to_string(std::int64_t(chunks) * 8) +
            " bytes, and the file has " + std::to_string(bytes) + "; re-export it";
  }
  exr_finish(&context);
  return why;
}

// The first attribute of the file's headers whose declared size runs past the end of the file, as
// "NAME (N bytes)", or empty. OpenEXR 3.1 allocates an attribute's declared size before reading it (a
// 293-byte file declaring a 2 GB string cost 2 GB), so the sizes are checked against the file first.
// Headers: the magic and version (8 bytes), then attributes (name, type name, int32 size, value), each
// header ended by an empty name (a multi-part file: headers until an empty one).
std::string oversized_attribute(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::error_code error;
  const std::uintmax_t bytes = fs::file_size(path, error);
  unsigned char start[8] = {};
  if (error || !in.read(reinterpret_cast<char*>(start), 8)) return {};
  if (start[0] != 0x76 || start[1] != 0x2f || start[2] != 0x31 || start[3] != 0x01) return {};  // not OpenEXR's magic
  const bool multipart = (start[5] & 0x10) != 0;
  auto read_name = [&](std::string& name) {  // false at the end of the file or past 255 characters
    name.clear();
    for (char c; in.get(c);) {
      if (c == '\0') return true;
      if (name.size() == 255) return false;
      name += c;
    }
    return false;
  };
  for (int header = 0; header < 1 << 16; ++header) {
    std::string name, type;
    if (!read_name(name) || name.empty()) return {};  // the end of the headers (or of a damaged file)
    do {
      std::int32_t size = 0;
      if (!read_name(type) || !in.read(reinterpret_cast<char*>(&size), 4)) return {};
      const std::uintmax_t at = std::uintmax_t(in.tellg());
      if (size < 0 || std::uintmax_t(size) > bytes - std::min(bytes, at))
        return name + " (" + std::to_string(size) + " bytes)";
      in.seekg(size, std::ios::cur);
      if (!read_name(name)) return {};
    } while (!name.empty());
    if (!multipart) return {};
  }
  return {};
}

class ExrImageReader final : public ImageReader {
 public:
  ExrImageReader(const fs::path& path, std::string_view role) : name_(path.string()), role_(role) {
    configure_exr_threads();
    if (const std::string attribute = oversized_attribute(path); !attribute.empty())
        fail(ErrorCode::input, name_,
             "is truncated or corrupt: its header's attribute " + attribute + " runs past the end of the file; re-export the " +
                 role_);
    try {
      file_ = std::make_unique<Imf::InputFile>(name_.c_str(), Imf::globalThreadCount());
    } catch (const std::exception& e) {
      if (const std::string why = truncated_offset_table(path); !why.empty()) fail(ErrorCode::input, name_, why);
      if (has_openexr_magic(path))  // an OpenEXR file whose header is cut short or damaged
        fail(ErrorCode::input, name_,
             "is truncated or corrupt (its OpenEXR header: " + openexr_reason(e.what(), name_) + "); re-export the " +
                 role_);
      fail(ErrorCode::input, name_,
           "is not an image kiln can read (" + openexr_reason(e.what(), name_) + "); give an EXR, PNG, TIFF or similar");
    }
    const Imf::Header& h = file_->header();
    if (h.hasType() && Imf::isDeepData(h.type()))
      fail(ErrorCode::input, name_, "is a deep OpenEXR image; kiln reads flat images only");
    window_ = h.dataWindow();
    header_.format = "openexr";
    header_.width = window_.max.x - window_.min.x + 1;
    header_.height = window_.max.y - window_.min.y + 1;
    header_.tiled = h.hasTileDescription();

    std::vector<std::string> names;
    for (auto c = h.channels().begin(); c != h.channels().end(); ++c) {
      if (c.channel().xSampling != 1 || c.channel().ySampling != 1)
        fail(ErrorCode::input, name_,
             "has subsampled channel " + std::string(c.name()) + "; kiln reads channels stored at every texel");
      names.emplace_back(c.name());
    }
    header_.channels = oiio_channel_order(names);
    bool uniform = true;
    for (const std::string& n : header_.channels) {
      types_.push_back(h.channels().findChannel(n)->type);
      uniform = uniform && types_.back() == types_.front();
    }
    // An uncompressed scanline line block is the line's channels one after another in the file's
    // (sorted) order, each `width` little-endian values: the byte offsets for read_rows' fast path.
    raw_lines_ = h.compression() == Imf::NO_COMPRESSION && !header_.tiled && std::endian::native == std::endian::little;
    // Zip and zips scanlines: the line blocks decompressed here by libdeflate on every core (OpenEXR 3.1
    // inflates with zlib: a 4096^2 float height's read 0.36-0.49 -> 0.21-0.27 s), then read as
    // uncompressed ones; RLE blocks (one line each) likewise, by rle_unpack.
    rle_ = h.compression() == Imf::RLE_COMPRESSION;
    chunk_lines_ = h.compression() == Imf::ZIP_COMPRESSION                                        ? 16
                   : h.compression() == Imf::ZIPS_COMPRESSION || h.compression() == Imf::RLE_COMPRESSION ? 1
                                                                                                   : 0;
    if (header_.tiled || std::endian::native != std::endian::little) chunk_lines_ = 0;
    for (const std::string& n : header_.channels) {
      std::size_t offset = 0;
      for (auto c = h.channels().begin(); c != h.channels().end() && c.name() != n; ++c)
        offset += c.channel().type == Imf::HALF ? 2 : 4;
      line_offsets_.push_back(offset * std::size_t(header_.width));
    }
    for (auto c = h.channels().begin(); c != h.channels().end(); ++c)
      line_bytes_ += (c.channel().type == Imf::HALF ? 2 : 4) * std::size_t(header_.width);
    // A file too small to hold the pixels it declares, even at its compression's largest expansion, is
    // refused before anything is allocated for them (a few KB declaring 16384^2 pixels, or thousands of
    // channels, would cost gigabytes first): as the PNG reader does.
    const double declared = double(line_bytes_) * double(header_.height);
    std::error_code size_error;
    const double file_bytes = double(fs::file_size(path, size_error));
    if (const double expansion = max_expansion(h.compression());
        !size_error && expansion > 0.0 && declared > double(1 << 20) && file_bytes * expansion < declared)
      fail(ErrorCode::input, name_,
           "is truncated or corrupt: its " + std::to_string(std::uint64_t(file_bytes)) + " bytes cannot hold " +
               std::to_string(header_.width) + "x" + std::to_string(header_.height) + " pixels of " +
               std::to_string(names.size()) + " channels (" + std::to_string(std::uint64_t(declared)) +
               " bytes; its compression expands at most " + std::to_string(int(expansion)) + " times); re-export the " +
               role_);
    // OpenImageIO's spec.format: the common type, or float for a mix (TypeDesc::basetype_merge).
    header_.pixel_type = types_.empty() ? "unknown" : uniform ? type_name(types_.front()) : "float";

    for (auto a = h.begin(); a != h.end(); ++a) {
      ImageAttribute out;
      out.name = a.name();
      if (const auto* s = dynamic_cast<const Imf::StringAttribute*>(&a.attribute())) {
        out.kind = ImageAttribute::Kind::string;
        out.text = s->value();
      } else if (const auto* f = dynamic_cast<const Imf::FloatAttribute*>(&a.attribute())) {
        out.kind = ImageAttribute::Kind::float32;
        out.number = f->value();
      } else if (const auto* i = dynamic_cast<const Imf::IntAttribute*>(&a.attribute())) {
        out.kind = ImageAttribute::Kind::int32;
        out.integer = i->value();
      } else {
        continue;
      }
      header_.attributes.push_back(std::move(out));
    }
  }

  void read_rows(int y0, int rows, int first, int last, float* out) override {
    if (y0 < 0 || rows <= 0 || y0 + rows > header_.height || first < 0 || last > int(types_.size()) || first >= last)
      fail(ErrorCode::internal, name_, "EXR rows or channels out of range");
    const std::size_t n = std::size_t(last - first);
    const std::size_t x_stride = n * sizeof(float), y_stride = x_stride * std::size_t(header_.width);
    // float and uint are both 4 bytes: uint channels land in `out` as stored and are converted in place.
    Imf::FrameBuffer frame;
    for (int c = first; c < last; ++c) {
      const Imf::PixelType type = types_[std::size_t(c)] == Imf::UINT ? Imf::UINT : Imf::FLOAT;
      frame.insert(header_.channels[std::size_t(c)],
                   Imf::Slice::Make(type, out + (c - first), Imath::V2i(window_.min.x, window_.min.y + y0),
                                    header_.width, rows, x_stride, y_stride));
    }
    const bool raw = raw_lines_;
    try {
      if (chunk_lines_ > 0) {
        read_zip_rows(y0, rows, first, last, out);
      } else if (raw) {
        // Uncompressed: each line's bytes as stored (OpenEXR's rawPixelData finds the block; its size is
        // checked here), copied out. OpenEXR's readPixels takes 4-6x as long for the same copy here
        // (39 ms for a 2048^2 float height map, 70-120 ms with its thread pool; this: 6-12 ms).
        for (int y = 0; y < rows; ++y) {
          const char* data = nullptr;
          int size = 0;
          file_->rawPixelData(window_.min.y + y0 + y, data, size);
          if (size < 0 || std::size_t(size) != line_bytes_)
            throw std::runtime_error("line " + std::to_string(y0 + y) + " holds " + std::to_string(size) + " bytes, not " +
                                     std::to_string(line_bytes_));
          copy_line(reinterpret_cast<const unsigned char*>(data), first, last, out + std::size_t(y) * (y_stride / sizeof(float)));
        }
      } else {
        file_->setFrameBuffer(frame);
        file_->readPixels(window_.min.y + y0, window_.min.y + y0 + rows - 1);
      }
    } catch (const std::exception& e) {
      fail(ErrorCode::input, name_, "is truncated or corrupt (" + openexr_reason(e.what(), name_) + "); re-export the " + role_);
    }
    const std::size_t count = std::size_t(rows) * std::size_t(header_.width);
    for (int c = first; c < last; ++c) {
      if (types_[std::size_t(c)] != Imf::UINT) continue;
      for (std::size_t t = 0; t < count; ++t) {
        float* v = out + t * n + std::size_t(c - first);
        std::uint32_t u;
        std::memcpy(&u, v, 4);
        // OpenImageIO's integer-to-float conversion (convert_type): v rounded to float, times 1 / max
        // in float. tests/unit_image_read.cpp checks it bit for bit.
        *v = float(u) * (1.0f / 4294967295.0f);
      }
    }
  }

 private:
  // Lines [y0, y0 + rows) of a zip or zips file into `out` (channels [first, last), floats; uint
  // channels as their bits, converted by read_rows): batches of line blocks read one after another,
  // decompressed on every core, then copied out. Throws std::runtime_error for a corrupt block.
  void read_zip_rows(int y0, int rows, int first, int last, float* out) {
    const std::size_t n = std::size_t(last - first), width = std::size_t(header_.width);
    const int first_chunk = y0 / chunk_lines_, end_chunk = (y0 + rows - 1) / chunk_lines_ + 1;
    const std::size_t chunk_bytes = line_bytes_ * std::size_t(chunk_lines_);
    const int batch = int(std::max<std::size_t>(1, (std::size_t(4) << 20) / chunk_bytes));
    const std::size_t threads = zip_threads();
    while (unzippers_.size() < threads) unzippers_.push_back(std::make_unique<Unzipper>());
    // Kept across calls: banded callers read a batch a call.
    std::vector<std::vector<char>>& stored = zip_stored_;
    std::vector<unsigned char>& lines = zip_lines_;
    if (stored.size() < std::size_t(batch)) stored.resize(std::size_t(batch));
    if (lines.size() < std::size_t(batch) * chunk_bytes) lines.resize(std::size_t(batch) * chunk_bytes);
    std::vector<std::size_t> sizes(static_cast<std::size_t>(batch));
    std::vector<char> ok(static_cast<std::size_t>(batch));
    for (int c0 = first_chunk; c0 < end_chunk; c0 += batch) {
      const int count = std::min(batch, end_chunk - c0);
      // The previous call's last block, when this call starts in it: decompressed then, copied now.
      const bool carried = c0 == first_chunk && carry_chunk_ == c0;
      if (carried) std::memcpy(lines.data(), carry_.data(), chunk_bytes);
      for (int k = carried ? 1 : 0; k < count; ++k) {  // the file is read here, in order
        const int chunk_y = (c0 + k) * chunk_lines_;
        const char* data = nullptr;
        int size = 0;
        file_->rawPixelData(window_.min.y + chunk_y, data, size);
        sizes[std::size_t(k)] = std::size_t(std::min(chunk_lines_, header_.height - chunk_y)) * line_bytes_;
        if (size <= 0 || std::size_t(size) > sizes[std::size_t(k)])
          throw std::runtime_error("line block " + std::to_string(chunk_y) + " holds " + std::to_string(size) +
                                   " bytes");
        stored[std::size_t(k)].assign(data, data + size);
      }
      const std::size_t used = std::min<std::size_t>(threads, std::size_t(count));
      for (std::size_t t = 0; t < used; ++t) unzippers_[t]->scratch.resize(chunk_bytes);
      run_on_threads(used, [&](std::size_t t) {
        Unzipper& u = *unzippers_[t];
        for (std::size_t k = t; k < std::size_t(count); k += used) {
          unsigned char* to = lines.data() + k * chunk_bytes;
          ok[k] = (carried && k == 0) ||
                  (rle_ ? rle_unpack(stored[k].data(), stored[k].size(), u.scratch.data(), to, sizes[k])
                        : zip_unpack(u.decompressor, stored[k].data(), stored[k].size(), u.scratch.data(), to, sizes[k]));
        }
      });
      for (int k = 0; k < count; ++k)
        if (!ok[std::size_t(k)])
          throw std::runtime_error("line block " + std::to_string((c0 + k) * chunk_lines_) + " does not decompress");
      const int line_first = std::max(y0, c0 * chunk_lines_);
      const int line_end = std::min(y0 + rows, (c0 + count) * chunk_lines_);
      if (c0 + count == end_chunk && line_end < std::min(header_.height, end_chunk * chunk_lines_)) {
        // This call ends inside its last block: a banded caller's next call starts there.
        carry_.assign(lines.begin() + std::ptrdiff_t(std::size_t(count - 1) * chunk_bytes),
                      lines.begin() + std::ptrdiff_t(std::size_t(count) * chunk_bytes));
        carry_chunk_ = end_chunk - 1;
      }
      for (int y = line_first; y < line_end; ++y)
        copy_line(lines.data() + std::size_t(y - c0 * chunk_lines_) * line_bytes_, first, last,
                  out + std::size_t(y - y0) * width * n);
    }
  }

  // Channels [first, last) of one uncompressed line block into `row` (interleaved floats; half
  // converted, uint as its bits).
  void copy_line(const unsigned char* line, int first, int last, float* row) const {
    const std::size_t n = std::size_t(last - first), width = std::size_t(header_.width);
    for (int c = first; c < last; ++c) {
      const unsigned char* from = line + line_offsets_[std::size_t(c)];
      float* to = row + (c - first);
      if (types_[std::size_t(c)] == Imf::HALF) {
        for (std::size_t x = 0; x < width; ++x) {
          std::uint16_t bits;
          std::memcpy(&bits, from + 2 * x, 2);
          Imath::half h;
          h.setBits(bits);
          to[x * n] = float(h);
        }
      } else if (n == 1) {
        std::memcpy(to, from, width * sizeof(float));
      } else {
        for (std::size_t x = 0; x < width; ++x) std::memcpy(to + x * n, from + 4 * x, 4);
      }
    }
  }

  std::string name_;
  std::string role_;
  std::unique_ptr<Imf::InputFile> file_;
  Imath::Box2i window_;
  std::vector<Imf::PixelType> types_;  // per channel, in header_.channels' order
  bool raw_lines_ = false;             // uncompressed scanlines on a little-endian host: read_rows copies
  std::vector<std::size_t> line_offsets_;  // per channel (header_.channels' order): its bytes in a line block
  std::size_t line_bytes_ = 0;             // a line block's pixel bytes
  int chunk_lines_ = 0;                    // zip 16, zips and RLE 1 (read_zip_rows), else 0
  bool rle_ = false;                       // RLE blocks (rle_unpack), else zip
  std::vector<std::unique_ptr<Unzipper>> unzippers_;
  std::vector<std::vector<char>> zip_stored_;  // a batch's line blocks as the file stores them
  std::vector<unsigned char> zip_lines_;       // the batch's lines decompressed
  // The last line block of a call that ended inside it, decompressed (a banded caller's next call
  // starts in it), and its index; -1: none.
  std::vector<unsigned char> carry_;
  int carry_chunk_ = -1;
};

}  // namespace

std::unique_ptr<ImageReader> open_exr_image(const fs::path& path, std::string_view role) {
  return std::make_unique<ExrImageReader>(path, role);
}

}  // namespace kiln
