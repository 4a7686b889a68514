#include "swarm/recording/mcap.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace swarm {
namespace {

// Record opcodes (spec: Records).
enum Op : std::uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

constexpr char kMagic[] = "\x89MCAP0\r\n";
constexpr std::size_t kMagicSize = 8;
constexpr std::size_t kFooterRecordSize = 1 + 8 + 8 + 8 + 4;

std::uint32_t crc32_update(std::uint32_t crc, std::string_view bytes) {
  // zlib's crc32 is the CRC-32 (IEEE 802.3) the spec means; it takes at most 4 GiB a call.
  while (!bytes.empty()) {
    const std::size_t n = std::min<std::size_t>(bytes.size(), 1u << 30);
    crc = static_cast<std::uint32_t>(
        ::crc32(crc, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(n)));
    bytes.remove_prefix(n);
  }
  return crc;
}

// Little-endian serialization (spec: Serialization).
void put_u8(std::string& out, std::uint8_t v) { out.push_back(static_cast<char>(v)); }
void put_u16(std::string& out, std::uint16_t v) {
  for (int i = 0; i < 2; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_u32(std::string& out, std::uint32_t v) {
  for (int i = 0; i < 4; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_u64(std::string& out, std::uint64_t v) {
  for (int i = 0; i < 8; ++i) out.push_back(static_cast<char>((v >> (8 * i)) & 0xff));
}
void put_string(std::string& out, std::string_view s) {
  put_u32(out, static_cast<std::uint32_t>(s.size()));
  out.append(s);
}
void put_map(std::string& out, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    put_string(body, k);
    put_string(body, v);
  }
  put_string(out, body);
}
// Appends <opcode><u64 length><content>.
void put_record(std::string& out, std::uint8_t op, std::string_view content) {
  put_u8(out, op);
  put_u64(out, content.size());
  out.append(content);
}

std::string schema_content(const McapSchema& s) {
  std::string c;
  put_u16(c, s.id);
  put_string(c, s.name);
  put_string(c, s.encoding);
  put_string(c, s.data);
  return c;
}

std::string channel_content(const McapChannel& ch) {
  std::string c;
  put_u16(c, ch.id);
  put_u16(c, ch.schema_id);
  put_string(c, ch.topic);
  put_string(c, ch.message_encoding);
  put_map(c, ch.metadata);
  return c;
}

// Reads fields of one record's content, throwing through `fail` when it ends too soon.
class Cursor {
 public:
  Cursor(std::string_view bytes, const std::function<void(const std::string&)>& fail)
      : b_(bytes), fail_(fail) {}
  std::uint8_t u8() { return static_cast<std::uint8_t>(take(1)[0]); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(take(2))); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(take(4))); }
  std::uint64_t u64() { return le(take(8)); }
  std::string_view string() { return take(u32()); }
  std::string_view bytes64() { return take(u64()); }
  std::map<std::string, std::string> map() {
    Cursor m(take(u32()), fail_);
    std::map<std::string, std::string> out;
    while (!m.done()) {
      const std::string k(m.string());
      out[k] = std::string(m.string());
    }
    return out;
  }
  std::string_view rest() { return take(b_.size()); }
  bool done() const { return b_.empty(); }
  std::size_t left() const { return b_.size(); }

 private:
  std::string_view take(std::uint64_t n) {
    if (n > b_.size()) fail_("record ends before its fields do");
    const std::string_view v = b_.substr(0, n);
    b_.remove_prefix(n);
    return v;
  }
  static std::uint64_t le(std::string_view s) {
    std::uint64_t v = 0;
    for (std::size_t i = s.size(); i-- > 0;) v = (v << 8) | static_cast<unsigned char>(s[i]);
    return v;
  }
  std::string_view b_;
  const std::function<void(const std::string&)>& fail_;
};

// What the zstd frames of `data` state they decompress to together: ZSTD_CONTENTSIZE_UNKNOWN
// when a frame does not say, ZSTD_CONTENTSIZE_ERROR when `data` is not a series of frames.
unsigned long long zstd_content_size(std::string_view data) {
  unsigned long long total = 0;
  bool known = true;
  while (!data.empty()) {
    const unsigned long long n = ZSTD_getFrameContentSize(data.data(), data.size());
    if (n == ZSTD_CONTENTSIZE_ERROR) return n;
    if (n == ZSTD_CONTENTSIZE_UNKNOWN) {
      known = false;
    } else if (n > kMcapMaxChunkBytes - total) {
      return kMcapMaxChunkBytes + 1;  // more than any chunk may hold (and no overflow)
    } else {
      total += n;
    }
    const std::size_t c = ZSTD_findFrameCompressedSize(data.data(), data.size());
    if (ZSTD_isError(c) || c == 0 || c > data.size()) return ZSTD_CONTENTSIZE_ERROR;
    data.remove_prefix(c);
  }
  return known ? total : ZSTD_CONTENTSIZE_UNKNOWN;
}

/// Reads a Schema or Channel record (op, then its body in `r`) into the maps; false for any
/// other record. Both appear in the summary and in the data section alike.
bool read_definition(std::uint8_t op, Cursor& r, std::map<std::uint16_t, McapSchema>& schemas,
                     std::map<std::uint16_t, McapChannel>& channels) {
  if (op == kSchema) {
    McapSchema sc;
    sc.id = r.u16();
    sc.name = r.string();
    sc.encoding = r.string();
    sc.data = r.string();
    schemas[sc.id] = sc;
    return true;
  }
  if (op == kChannel) {
    McapChannel ch;
    ch.id = r.u16();
    ch.schema_id = r.u16();
    ch.topic = r.string();
    ch.message_encoding = r.string();
    ch.metadata = r.map();
    channels[ch.id] = ch;
    return true;
  }
  return false;
}

}  // namespace

// ---- Writer -----------------------------------------------------------------------------------

struct McapWriter::ChunkIndex {
  std::uint64_t start_ns, end_ns, offset, length;
  std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  std::uint64_t message_index_length, compressed_size, uncompressed_size;
};

McapWriter::McapWriter(const std::string& path, McapCompression compression,
                       std::size_t chunk_bytes, int zstd_level, const std::string& library)
    : path_(path), compression_(compression), chunk_bytes_(chunk_bytes), zstd_level_(zstd_level) {
  file_ = std::fopen(path.c_str(), "wb");
  if (!file_) throw std::runtime_error("cannot write " + path + ": " + std::strerror(errno));
  std::setvbuf(file_, nullptr, _IOFBF, 1u << 20);
  if (compression_ == McapCompression::kZstd) zstd_ = ZSTD_createCCtx();
  chunk_.reserve(chunk_bytes_ + (chunk_bytes_ >> 2));
  std::string head(kMagic, kMagicSize);
  std::string header;
  put_string(header, "");  // profile: none of the well-known ones
  put_string(header, library);
  put_record(head, kHeader, header);
  put(head);
}

McapWriter::~McapWriter() {
  if (!closed_ && file_) {
    try {
      close();
    } catch (const std::exception&) {
      // a destructor cannot report it; close() explicitly to see the error
    }
  }
  if (file_) std::fclose(file_);
  if (zstd_) ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(zstd_));
}

void McapWriter::check_open() const {
  if (closed_) throw std::logic_error("McapWriter: " + path_ + " is already closed");
}

void McapWriter::put(std::string_view bytes) {
  if (std::fwrite(bytes.data(), 1, bytes.size(), file_) != bytes.size()) {
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  }
  data_crc_ = crc32_update(data_crc_, bytes);
  offset_ += bytes.size();
}

std::uint16_t McapWriter::add_schema(const std::string& name, const std::string& encoding,
                                     const std::string& data) {
  check_open();
  McapSchema s{static_cast<std::uint16_t>(schemas_.size() + 1), name, encoding, data};
  put_record(chunk_, kSchema, schema_content(s));
  schemas_.push_back(std::move(s));
  return schemas_.back().id;
}

std::uint16_t McapWriter::add_channel(const std::string& topic, std::uint16_t schema_id,
                                      const std::string& message_encoding,
                                      const std::map<std::string, std::string>& metadata) {
  check_open();
  if (schema_id > schemas_.size()) throw std::logic_error("McapWriter: no schema " + std::to_string(schema_id));
  McapChannel ch{static_cast<std::uint16_t>(channels_.size()), schema_id, topic, message_encoding,
                 metadata};
  put_record(chunk_, kChannel, channel_content(ch));
  channels_.push_back(std::move(ch));
  sequence_.push_back(0);
  channel_counts_.push_back(0);
  return channels_.back().id;
}

void McapWriter::write(std::uint16_t channel, std::uint64_t log_time_ns, std::string_view data) {
  check_open();
  if (channel >= channels_.size()) throw std::logic_error("McapWriter: no channel " + std::to_string(channel));
  std::string& index = chunk_message_index_[channel];
  put_u64(index, log_time_ns);
  put_u64(index, chunk_.size());
  put_u8(chunk_, kMessage);
  put_u64(chunk_, 2 + 4 + 8 + 8 + data.size());
  put_u16(chunk_, channel);
  put_u32(chunk_, sequence_[channel]++);
  put_u64(chunk_, log_time_ns);
  put_u64(chunk_, log_time_ns);
  chunk_.append(data);
  if (!chunk_has_messages_) {
    chunk_start_ns_ = chunk_end_ns_ = log_time_ns;
    chunk_has_messages_ = true;
  }
  chunk_start_ns_ = std::min(chunk_start_ns_, log_time_ns);
  chunk_end_ns_ = std::max(chunk_end_ns_, log_time_ns);
  if (message_count_ == 0) start_ns_ = end_ns_ = log_time_ns;
  start_ns_ = std::min(start_ns_, log_time_ns);
  end_ns_ = std::max(end_ns_, log_time_ns);
  ++message_count_;
  ++channel_counts_[channel];
  if (chunk_.size() >= chunk_bytes_) flush_chunk();
}

void McapWriter::flush_chunk() {
  if (chunk_.empty()) return;
  std::string_view records = chunk_;
  std::string compression;
  if (compression_ == McapCompression::kZstd) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n =
        ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_), compressed_.data(), compressed_.size(),
                          chunk_.data(), chunk_.size(), zstd_level_);
    if (ZSTD_isError(n)) {
      throw std::runtime_error("zstd cannot compress a chunk of " + path_ + ": " +
                               ZSTD_getErrorName(n));
    }
    compressed_.resize(n);
    records = compressed_;
    compression = "zstd";
  }
  ChunkIndex ci{};
  ci.start_ns = chunk_has_messages_ ? chunk_start_ns_ : 0;
  ci.end_ns = chunk_has_messages_ ? chunk_end_ns_ : 0;
  ci.offset = offset_;
  ci.compressed_size = records.size();
  ci.uncompressed_size = chunk_.size();
  std::string head;
  put_u64(head, ci.start_ns);
  put_u64(head, ci.end_ns);
  put_u64(head, chunk_.size());
  put_u32(head, crc32_update(0, chunk_));
  put_string(head, compression);
  put_u64(head, records.size());
  std::string prefix;
  put_u8(prefix, kChunk);
  put_u64(prefix, head.size() + records.size());
  put(prefix);
  put(head);
  put(records);
  ci.length = offset_ - ci.offset;
  const std::uint64_t index_start = offset_;
  std::string indexes;
  for (const auto& [channel, pairs] : chunk_message_index_) {
    ci.message_index_offsets[channel] = offset_ + indexes.size();
    std::string c;
    put_u16(c, channel);
    put_string(c, pairs);
    put_record(indexes, kMessageIndex, c);
  }
  put(indexes);
  ci.message_index_length = offset_ - index_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  chunk_message_index_.clear();
  chunk_has_messages_ = false;
}

void McapWriter::add_metadata(const std::string& name,
                              const std::map<std::string, std::string>& values) {
  check_open();
  std::string c;
  put_string(c, name);
  put_map(c, values);
  std::string record;
  put_record(record, kMetadata, c);
  metadata_indexes_.push_back({offset_, record.size(), name});
  put(record);
}

void McapWriter::close() {
  check_open();
  flush_chunk();
  {
    std::string c;
    put_u32(c, data_crc_);
    std::string record;
    put_record(record, kDataEnd, c);
    put(record);
  }
  // Summary: one group per opcode, in the order the spec's example gives.
  const std::uint64_t summary_start = offset_;
  data_crc_ = 0;  // from here on: the summary CRC
  struct Group {
    std::uint8_t op;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](std::uint8_t op, const std::vector<std::string>& contents) {
    if (contents.empty()) return;
    std::string bytes;
    for (const auto& c : contents) put_record(bytes, op, c);
    groups.push_back({op, offset_, bytes.size()});
    put(bytes);
  };
  std::vector<std::string> contents;
  for (const auto& s : schemas_) contents.push_back(schema_content(s));
  group(kSchema, contents);
  contents.clear();
  for (const auto& ch : channels_) contents.push_back(channel_content(ch));
  group(kChannel, contents);
  contents.clear();
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::string c;
    put_u64(c, ci.start_ns);
    put_u64(c, ci.end_ns);
    put_u64(c, ci.offset);
    put_u64(c, ci.length);
    std::string offsets;
    for (const auto& [channel, off] : ci.message_index_offsets) {
      put_u16(offsets, channel);
      put_u64(offsets, off);
    }
    put_string(c, offsets);
    put_u64(c, ci.message_index_length);
    put_string(c, compression_ == McapCompression::kZstd ? "zstd" : "");
    put_u64(c, ci.compressed_size);
    put_u64(c, ci.uncompressed_size);
    contents.push_back(std::move(c));
  }
  group(kChunkIndex, contents);
  contents.clear();
  for (const auto& mi : metadata_indexes_) {
    std::string c;
    put_u64(c, mi.offset);
    put_u64(c, mi.length);
    put_string(c, mi.name);
    contents.push_back(std::move(c));
  }
  group(kMetadataIndex, contents);
  {
    std::string c;
    put_u64(c, message_count_);
    put_u16(c, static_cast<std::uint16_t>(schemas_.size()));
    put_u32(c, static_cast<std::uint32_t>(channels_.size()));
    put_u32(c, 0);  // attachments
    put_u32(c, static_cast<std::uint32_t>(metadata_indexes_.size()));
    put_u32(c, static_cast<std::uint32_t>(chunk_indexes_.size()));
    put_u64(c, message_count_ ? start_ns_ : 0);
    put_u64(c, message_count_ ? end_ns_ : 0);
    std::string counts;
    for (std::size_t i = 0; i < channels_.size(); ++i) {
      put_u16(counts, static_cast<std::uint16_t>(i));
      put_u64(counts, channel_counts_[i]);
    }
    put_string(c, counts);
    contents = {c};
    group(kStatistics, contents);
  }
  const std::uint64_t summary_offset_start = offset_;
  {
    std::string bytes;
    for (const Group& g : groups) {
      std::string c;
      put_u8(c, g.op);
      put_u64(c, g.start);
      put_u64(c, g.length);
      put_record(bytes, kSummaryOffset, c);
    }
    put(bytes);
  }
  std::string footer;
  put_u8(footer, kFooter);
  put_u64(footer, 8 + 8 + 4);
  put_u64(footer, summary_start);
  put_u64(footer, summary_offset_start);
  // The summary CRC covers the summary, the summary offsets and the footer up to this field.
  const std::uint32_t summary_crc = crc32_update(data_crc_, footer);
  put_u32(footer, summary_crc);
  footer.append(kMagic, kMagicSize);
  put(footer);
  closed_ = true;
  if (std::fflush(file_) != 0 || std::ferror(file_)) {
    throw std::runtime_error("cannot write " + path_ + ": " + std::strerror(errno));
  }
}

// ---- Reader -----------------------------------------------------------------------------------

McapReader::McapReader(const std::string& path) : path_(path) {
  // O_NONBLOCK: a FIFO in its place is refused below instead of waiting for a writer.
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) throw McapError("cannot read " + path + ": " + std::strerror(errno));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    ::close(fd);
    throw McapError("cannot read " + path + ": " + std::strerror(errno));
  }
  if (!S_ISREG(st.st_mode)) {
    ::close(fd);
    throw McapError("cannot read " + path + ": not a regular file");
  }
  size_ = static_cast<std::size_t>(st.st_size);
  if (size_ > 0) {
    void* m = ::mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (m == MAP_FAILED) {
      ::close(fd);
      throw McapError("cannot map " + path + ": " + std::strerror(errno));
    }
    data_ = static_cast<const unsigned char*>(m);
  }
  ::close(fd);
  zstd_ = ZSTD_createDCtx();
  const std::string_view all(reinterpret_cast<const char*>(data_), size_);
  if (size_ < 2 * kMagicSize + kFooterRecordSize || all.substr(0, kMagicSize) != std::string_view(kMagic, kMagicSize)) {
    fail("not an MCAP file (no MCAP magic bytes at its start)");
  }
  if (all.substr(size_ - kMagicSize) != std::string_view(kMagic, kMagicSize)) {
    fail("no MCAP magic bytes at its end (the file was not closed: a run still going, or cut short)");
  }
  const std::function<void(const std::string&)> fail_fn = [this](const std::string& w) { fail(w); };
  // Header.
  {
    Cursor c(all.substr(kMagicSize), fail_fn);
    if (c.u8() != kHeader) fail("the first record is not a Header");
    Cursor h(c.bytes64(), fail_fn);
    profile_ = std::string(h.string());
    library_ = std::string(h.string());
  }
  // Footer.
  const std::size_t footer_at = size_ - kMagicSize - kFooterRecordSize;
  Cursor f(all.substr(footer_at, kFooterRecordSize), fail_fn);
  if (f.u8() != kFooter || f.u64() != 20) fail("the last record is not a Footer");
  const std::uint64_t summary_start = f.u64();
  f.u64();  // summary_offset_start: we read the summary in one pass
  const std::uint32_t summary_crc = f.u32();
  if (summary_start == 0) return;  // no summary: everything comes from the data section
  if (summary_start >= footer_at) fail("the footer's summary offset is past the footer");
  if (summary_crc != 0 &&
      crc32_update(0, all.substr(summary_start, footer_at + kFooterRecordSize - 4 - summary_start)) !=
          summary_crc) {
    fail("the summary's CRC does not match (the file is damaged)");
  }
  Cursor s(all.substr(summary_start, footer_at - summary_start), fail_fn);
  while (!s.done()) {
    const std::uint8_t op = s.u8();
    Cursor r(s.bytes64(), fail_fn);
    if (read_definition(op, r, schemas_, channels_)) continue;
    if (op == kStatistics) {
      r.u64();
      r.u16();
      r.u32();
      r.u32();
      r.u32();
      r.u32();
      r.u64();
      r.u64();
      Cursor counts(r.string(), fail_fn);
      while (!counts.done()) {
        const std::uint16_t id = counts.u16();
        counts_[id] = counts.u64();
      }
    } else if (op == kChunkIndex) {
      for (int i = 0; i < 4; ++i) r.u64();
      r.string();
      r.u64();
      ++compressions_[std::string(r.string())];
    } else if (op == kMetadataIndex) {
      const std::uint64_t at = r.u64();
      const std::uint64_t length = r.u64();
      if (at >= size_ || length > size_ - at) fail("a metadata index points outside the file");
      Cursor m(all.substr(at, length), fail_fn);
      if (m.u8() != kMetadata) fail("a metadata index does not point at a Metadata record");
      Cursor mc(m.bytes64(), fail_fn);
      McapMetadata md;
      md.name = mc.string();
      md.values = mc.map();
      metadata_.push_back(std::move(md));
    }
  }
}

McapReader::~McapReader() {
  if (data_) ::munmap(const_cast<unsigned char*>(data_), size_);
  if (zstd_) ZSTD_freeDCtx(static_cast<ZSTD_DCtx*>(zstd_));
}

void McapReader::fail(const std::string& what) const {
  throw McapError(path_ + ": " + what);
}

const McapMetadata* McapReader::metadata(const std::string& name) const {
  for (const auto& m : metadata_) {
    if (m.name == name) return &m;
  }
  return nullptr;
}

void McapReader::for_each_message(
    const std::function<void(const McapChannel&, const McapMessage&)>& fn) {
  const std::string_view all(reinterpret_cast<const char*>(data_), size_);
  const std::function<void(const std::string&)> fail_fn = [this](const std::string& w) { fail(w); };
  // The data section runs from after the header to the Data End record (or the footer).
  Cursor c(all.substr(kMagicSize, size_ - 2 * kMagicSize), fail_fn);
  c.u8();
  c.bytes64();  // the header
  const bool had_metadata = !metadata_.empty();
  decompressed_ = 0;
  std::uint32_t crc = crc32_update(0, all.substr(0, size_ - kMagicSize - c.left()));
  while (!c.done()) {
    const std::size_t at = size_ - kMagicSize - c.left();
    const std::uint8_t op = c.u8();
    const std::string_view content = c.bytes64();
    if (op == kDataEnd) {
      Cursor d(content, fail_fn);
      const std::uint32_t expected = d.u32();
      if (expected != 0 && expected != crc) fail("the data section's CRC does not match (the file is damaged)");
      return;
    }
    if (op == kFooter) return;  // no Data End record: an older or minimal writer
    crc = crc32_update(crc, all.substr(at, size_ - kMagicSize - c.left() - at));
    if (op == kChunk) {
      Cursor k(content, fail_fn);
      k.u64();
      k.u64();
      const std::uint64_t uncompressed_size = k.u64();
      const std::uint32_t uncompressed_crc = k.u32();
      const std::string compression(k.string());
      const std::string_view records = k.bytes64();
      // The stated size is checked before anything is allocated for it: against the cap, what
      // the file's chunks may decompress to together, and the zstd frame's own statement.
      if (uncompressed_size > kMcapMaxChunkBytes) {
        fail("a chunk at byte " + std::to_string(at) + " states " + std::to_string(uncompressed_size) +
             " bytes uncompressed, more than the " + std::to_string(kMcapMaxChunkBytes >> 20) +
             " MiB a chunk may hold (docs/recordings.md)");
      }
      decompressed_ += uncompressed_size;
      if (decompressed_ > kMcapMaxExpansion * size_) {
        fail("its chunks state " + std::to_string(decompressed_) + " bytes uncompressed by byte " +
             std::to_string(at) + ", more than " + std::to_string(kMcapMaxExpansion) +
             " times the file's " + std::to_string(size_) + " bytes (docs/recordings.md)");
      }
      std::string_view plain;
      if (compression.empty()) {
        if (records.size() != uncompressed_size) {
          fail("an uncompressed chunk at byte " + std::to_string(at) + " holds " +
               std::to_string(records.size()) + " bytes but states " + std::to_string(uncompressed_size));
        }
        plain = records;
      } else if (compression == "zstd") {
        const unsigned long long framed = zstd_content_size(records);
        if (framed == ZSTD_CONTENTSIZE_ERROR) fail("a zstd chunk at byte " + std::to_string(at) + " is not zstd data");
        if (framed != ZSTD_CONTENTSIZE_UNKNOWN && framed != uncompressed_size) {
          fail("a zstd chunk at byte " + std::to_string(at) + " states " + std::to_string(uncompressed_size) +
               " bytes uncompressed but its zstd frame " + std::to_string(framed));
        }
        scratch_.resize(uncompressed_size);
        const std::size_t n = ZSTD_decompressDCtx(static_cast<ZSTD_DCtx*>(zstd_), scratch_.data(),
                                                  scratch_.size(), records.data(), records.size());
        if (ZSTD_isError(n) || n != uncompressed_size) fail("a zstd chunk does not decompress to its stated size");
        plain = scratch_;
      } else {
        fail("a chunk is compressed with '" + compression +
             "', which this reader does not read (it reads zstd and uncompressed chunks)");
      }
      if (uncompressed_crc != 0 && crc32_update(0, plain) != uncompressed_crc) {
        fail("a chunk's CRC does not match (the file is damaged)");
      }
      walk_records(plain, fn);
    } else if (op == kMetadata && !had_metadata) {
      Cursor mc(content, fail_fn);
      McapMetadata md;
      md.name = mc.string();
      md.values = mc.map();
      metadata_.push_back(std::move(md));
    } else if (op == kSchema || op == kChannel || op == kMessage) {
      std::string one;
      put_record(one, op, content);
      walk_records(one, fn);
    }
  }
}

void McapReader::walk_records(std::string_view records,
                              const std::function<void(const McapChannel&, const McapMessage&)>& fn) {
  const std::function<void(const std::string&)> fail_fn = [this](const std::string& w) { fail(w); };
  Cursor c(records, fail_fn);
  while (!c.done()) {
    const std::uint8_t op = c.u8();
    Cursor r(c.bytes64(), fail_fn);
    if (read_definition(op, r, schemas_, channels_)) continue;
    if (op == kMessage) {
      McapMessage m;
      m.channel_id = r.u16();
      m.sequence = r.u32();
      m.log_time_ns = r.u64();
      m.publish_time_ns = r.u64();
      m.data = r.rest();
      const auto ch = channels_.find(m.channel_id);
      if (ch == channels_.end()) fail("a message on channel " + std::to_string(m.channel_id) + " comes before its Channel record");
      if (fn) fn(ch->second, m);
    }  // other records inside a chunk carry nothing we read
  }
}

}  // namespace swarm
