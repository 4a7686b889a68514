#pragma once
// MCAP files (https://mcap.dev/spec, major version 0): a writer and a reader of our own.
// The writer puts schemas, channels and messages into chunks compressed with zstd (or none),
// each followed by its message indexes, and closes the file with a Data End record (CRC of the
// data section), a summary (schemas, channels, chunk indexes, metadata indexes, statistics),
// summary offsets and the footer (CRC of the summary). The reader walks the data section,
// checks every CRC it finds and decompresses chunks (zstd or none); it reads files of any MCAP
// writer that uses those compressions. No DDS, no Box2D, no swarmsim types.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace swarm {

/// What a reader throws for a file it refuses (missing, unreadable, not MCAP, damaged, lying
/// about its sizes, not a recording this build reads): the input is wrong, not the machine.
/// The message names the file and what is wrong.
class McapError : public std::runtime_error {
 public:
  explicit McapError(const std::string& what) : std::runtime_error(what) {}
};

/// How chunks are compressed: "zstd" (libzstd) or "" (none).
enum class McapCompression { kNone, kZstd };

/// A Schema record: how the messages of the channels that name it are laid out.
struct McapSchema {
  std::uint16_t id = 0;    ///< unique in the file, never 0
  std::string name;        ///< e.g. "swarm.Poses"
  std::string encoding;    ///< e.g. "jsonschema"
  std::string data;        ///< the schema document
};

/// A Channel record: one stream of messages on a topic.
struct McapChannel {
  std::uint16_t id = 0;                         ///< unique in the file
  std::uint16_t schema_id = 0;                  ///< 0: no schema
  std::string topic;                            ///< e.g. "/poses"
  std::string message_encoding;                 ///< e.g. "json"
  std::map<std::string, std::string> metadata;  ///< free key-value pairs
};

/// A Metadata record: named key-value pairs about the whole file.
struct McapMetadata {
  std::string name;                           ///< e.g. "swarm.run"
  std::map<std::string, std::string> values;  ///< free key-value pairs
};

/// One Message record as read back; `data` points into the reader's buffers and is valid
/// only during the callback it is passed to.
struct McapMessage {
  std::uint16_t channel_id = 0;     ///< the channel it was written on
  std::uint32_t sequence = 0;       ///< per-channel counter from 0
  std::uint64_t log_time_ns = 0;    ///< ns (our files: simulated time)
  std::uint64_t publish_time_ns = 0;  ///< ns (our files: the same as log_time_ns)
  std::string_view data;            ///< the encoded message
};

/// Writes one MCAP file. Every call throws std::runtime_error with the reason when the file
/// cannot be written; close() (or the destructor) completes the file, before which it is not a
/// valid MCAP file.
class McapWriter {
 public:
  /// Creates `path` (truncating it). `chunk_bytes`: uncompressed size at which a chunk is
  /// closed; `zstd_level`: libzstd's level (1 fastest .. 19; on our recordings 1 compresses as
  /// well as 3 in half the time, docs/performance.md).
  explicit McapWriter(const std::string& path, McapCompression compression = McapCompression::kZstd,
                      std::size_t chunk_bytes = 4u << 20, int zstd_level = 1,
                      const std::string& library = "swarmsim");
  ~McapWriter();
  McapWriter(const McapWriter&) = delete;
  McapWriter& operator=(const McapWriter&) = delete;

  /// Adds a schema; its id (1, 2, ...).
  std::uint16_t add_schema(const std::string& name, const std::string& encoding,
                           const std::string& data);
  /// Adds a channel on `topic` whose messages follow schema `schema_id` (0: none); its id.
  std::uint16_t add_channel(const std::string& topic, std::uint16_t schema_id,
                            const std::string& message_encoding,
                            const std::map<std::string, std::string>& metadata = {});
  /// Writes one message on `channel` at `log_time_ns` (also its publish time).
  void write(std::uint16_t channel, std::uint64_t log_time_ns, std::string_view data);
  /// Writes a Metadata record (outside chunks, indexed in the summary).
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& values);
  /// Completes the file: last chunk, Data End, summary, footer. Further calls throw.
  void close();
  /// Bytes written to the file so far (the whole file after close()).
  std::uint64_t bytes_written() const { return offset_; }

 private:
  struct ChunkIndex;
  void put(std::string_view bytes);  // to the file, counting offset and the data CRC
  void flush_chunk();
  void check_open() const;

  std::FILE* file_ = nullptr;
  std::string path_;
  McapCompression compression_;
  std::size_t chunk_bytes_;
  int zstd_level_;
  std::uint64_t offset_ = 0;
  std::uint32_t data_crc_ = 0;
  bool closed_ = false;
  std::vector<McapSchema> schemas_;
  std::vector<McapChannel> channels_;
  std::vector<std::uint32_t> sequence_;        // next sequence number, by channel id
  std::vector<std::uint64_t> channel_counts_;  // messages, by channel id
  std::string chunk_;                          // uncompressed records of the open chunk
  std::string compressed_;                     // scratch for the compressed chunk
  std::uint64_t chunk_start_ns_ = 0, chunk_end_ns_ = 0;
  bool chunk_has_messages_ = false;
  std::map<std::uint16_t, std::string> chunk_message_index_;  // channel -> (time, offset) pairs
  std::vector<ChunkIndex> chunk_indexes_;
  struct MetadataIndex {
    std::uint64_t offset, length;
    std::string name;
  };
  std::vector<MetadataIndex> metadata_indexes_;
  std::uint64_t message_count_ = 0;
  std::uint64_t start_ns_ = 0, end_ns_ = 0;
  void* zstd_ = nullptr;  // ZSTD_CCtx
};

/// The most a chunk may state it decompresses to (docs/recordings.md): 64 MiB. Our writer closes
/// chunks at about 4 MiB (plus the message that crosses it); a chunk stating more is refused
/// before anything is allocated for it.
inline constexpr std::uint64_t kMcapMaxChunkBytes = 64ull << 20;
/// The most the chunks of a file may decompress to together, as a multiple of the file's size
/// (our recordings decompress to 3 to 6 times their size; one in which no robot ever moved, to
/// about 560 times): what a reader that keeps everything (the viewer) holds stays proportional
/// to the file.
inline constexpr std::uint64_t kMcapMaxExpansion = 1000;

/// Reads one MCAP file (mapped into memory). The constructor checks the magic bytes, the
/// header, the footer and the summary CRC, and reads the summary (schemas, channels,
/// statistics, metadata) when the file has one; for_each_message() walks the data section.
/// Every length read from the file is checked against the bytes it claims before anything is
/// allocated: records, strings and maps against the bytes left around them, a chunk's
/// decompressed size against kMcapMaxChunkBytes, its zstd frame and kMcapMaxExpansion.
/// Throws McapError naming the file and what is wrong.
class McapReader {
 public:
  /// Opens and checks `path`.
  explicit McapReader(const std::string& path);
  ~McapReader();
  McapReader(const McapReader&) = delete;
  McapReader& operator=(const McapReader&) = delete;

  /// The Header record's profile and library strings.
  const std::string& profile() const { return profile_; }
  const std::string& library() const { return library_; }  ///< the writer's name
  /// Schemas and channels by id (from the summary, and from the data section once walked).
  const std::map<std::uint16_t, McapSchema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, McapChannel>& channels() const { return channels_; }  ///< by id
  /// Metadata records, in file order.
  const std::vector<McapMetadata>& metadata() const { return metadata_; }
  /// The metadata record called `name`, or nullptr.
  const McapMetadata* metadata(const std::string& name) const;
  /// Messages per channel id, from the Statistics record (empty when the file has none).
  const std::map<std::uint16_t, std::uint64_t>& statistics_counts() const { return counts_; }
  /// Chunks in the data section, by compression ("zstd", "" ...), from the summary.
  const std::map<std::string, std::uint64_t>& chunk_compressions() const { return compressions_; }
  /// Calls `fn` for every message in file order (chunks decompressed, CRCs checked).
  void for_each_message(const std::function<void(const McapChannel&, const McapMessage&)>& fn);

 private:
  // Schema, Channel and Message records of a chunk (or one record of the data section).
  void walk_records(std::string_view records,
                    const std::function<void(const McapChannel&, const McapMessage&)>& fn);
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  const unsigned char* data_ = nullptr;
  std::size_t size_ = 0;
  std::string profile_, library_;
  std::map<std::uint16_t, McapSchema> schemas_;
  std::map<std::uint16_t, McapChannel> channels_;
  std::vector<McapMetadata> metadata_;
  std::map<std::uint16_t, std::uint64_t> counts_;
  std::map<std::string, std::uint64_t> compressions_;
  std::string scratch_;  // a decompressed chunk
  std::uint64_t decompressed_ = 0;  // bytes the chunks walked so far decompressed to
  void* zstd_ = nullptr;  // ZSTD_DCtx
};

}  // namespace swarm
