#pragma once
/// @file
/// A small MCAP writer and reader (https://mcap.dev/spec, major version 0), written from the
/// spec because Debian 12 has no C++ MCAP package. The recorder writes the DDS samples it sees
/// into an MCAP file, which Foxglove and the field's other tools open; the replay tool and the
/// analysis read it back with Reader. Bytes in, bytes out: nothing here knows DDS.
///
/// What of the spec is implemented. Records: Header, Footer, Schema, Channel, Message, Chunk
/// (compression "zstd" through libzstd, or "" for none), Message Index, Chunk Index,
/// Statistics, Summary Offset, Data End. The Writer writes an indexed file: the header; each
/// Schema and Channel in the data section when it is added (outside chunks); messages in
/// chunks of about WriterOptions::chunk_size uncompressed bytes, each chunk followed by one
/// Message Index per channel in it; Data End with the CRC of the data section; a summary of
/// Schema, Channel, Statistics and Chunk Index groups, one Summary Offset per group; the footer
/// with the summary's CRC; the trailing magic. Every CRC is computed. Not implemented:
/// attachments, metadata and their indexes, lz4, messages outside chunks (the Reader skips
/// them, and every record it does not know).
///
/// Crash behaviour: a chunk is written and flushed to the kernel as soon as it is full, so a
/// killed recorder leaves a file whose complete chunks a streaming reader (Reader::recover,
/// or @mcap/core's McapStreamReader) reads; only the open chunk and the summary are lost. Such
/// a file has no footer: the indexed Reader refuses it, saying so and where the recoverable
/// part ends.
///
/// Not for the control path: write() copies into the open chunk and allocates while it grows,
/// and a full chunk is compressed and written on the calling thread.

#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace segway::mcap {

/// A schema record (id 0 is reserved by the spec for "no schema").
struct Schema {
  std::uint16_t id = 0;
  std::string name;
  std::string encoding;  ///< e.g. "omgidl", "ros2msg"; "" for none
  std::string data;      ///< the schema text or bytes
  bool operator==(const Schema&) const = default;
};

/// A channel record: one topic with one message encoding.
struct Channel {
  std::uint16_t id = 0;
  std::uint16_t schema_id = 0;  ///< 0: no schema
  std::string topic;
  std::string message_encoding;  ///< e.g. "cdr"
  std::map<std::string, std::string> metadata;
  bool operator==(const Channel&) const = default;
};

struct WriterOptions {
  std::string profile;               ///< the header's profile ("" or a well-known one, e.g. "ros2")
  std::string library = "segway-rt";  ///< the header's library field
  std::size_t chunk_size = 1 << 20;  ///< a chunk is written when its records reach this many bytes
  int zstd_level = 3;
  bool compress = true;  ///< zstd chunks; false: uncompressed ("") chunks
};

/// Writes an indexed MCAP file (see the file comment). Not thread-safe.
class Writer {
 public:
  /// Creates (truncates) the file and writes the magic and the header.
  /// @throws std::runtime_error naming the file and the system's reason.
  explicit Writer(const std::string& path, WriterOptions options = {});
  ~Writer();  ///< close()s; never throws (a failure there is swallowed)
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// Before the channels that use it. @throws std::invalid_argument for id 0 or a duplicate id.
  void add_schema(const Schema& schema);
  /// Before the messages on it. @throws std::invalid_argument for a duplicate id or a
  /// schema_id (other than 0) that was not added.
  void add_channel(const Channel& channel);
  /// Appends a message to the open chunk; writes the chunk when it is full.
  /// @throws std::invalid_argument for a channel that was not added; std::runtime_error when
  /// writing fails or after close().
  void write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
             std::uint64_t publish_time, const void* data, std::size_t size);
  /// Writes the open chunk, Data End, the summary, the summary offsets, the footer and the
  /// magic, and closes the file. Idempotent. @throws std::runtime_error naming the file.
  void close();

  std::uint64_t messages() const { return message_count_; }
  std::uint64_t chunks() const { return chunk_count_; }
  std::uint64_t bytes_written() const { return offset_; }  ///< handed to the file so far

 private:
  struct FileCloser {
    void operator()(std::FILE* f) const { std::fclose(f); }
  };
  struct ZstdFree {
    void operator()(void* cctx) const;
  };

  void write_out(const void* data, std::size_t size);
  void write_out(const std::vector<std::uint8_t>& bytes) { write_out(bytes.data(), bytes.size()); }
  void check_open(const char* what) const;
  void flush_chunk();
  [[noreturn]] void fail(const std::string& what) const;

  std::string path_;
  WriterOptions options_;
  std::unique_ptr<std::FILE, FileCloser> file_;
  std::unique_ptr<void, ZstdFree> zstd_;
  bool closed_ = false;
  bool failed_ = false;  // a write failed: the file is not finished, close() only closes it
  std::uint64_t offset_ = 0;   // bytes handed to the file
  std::uint32_t data_crc_ = 0;  // CRC32 of them (the data section, until Data End)
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  // The open chunk: its records, their log time span, and each channel's (log_time, offset).
  // Every buffer here is cleared, never freed, between chunks: after the first few chunks a
  // recording of any length allocates nothing more but chunk_indexes_'s growth.
  std::vector<std::uint8_t> chunk_;
  std::vector<std::uint8_t> compressed_;
  std::vector<std::uint8_t> scratch_;  // a chunk's header, then its message indexes
  std::uint64_t chunk_start_time_ = 0, chunk_end_time_ = 0;
  std::map<std::uint16_t, std::vector<std::pair<std::uint64_t, std::uint64_t>>> chunk_message_index_;  // empty: not in it
  // The summary's Chunk Index records, serialized as each chunk is written: about 80 + 10 bytes
  // per channel per chunk (159 KB for the soak's hour of the loop), in one buffer (1 MiB, touched at once)
  // rather than a structure and a map per chunk (1.3 KB per chunk on the heap, fragmented).
  std::vector<std::uint8_t> chunk_indexes_;
  std::uint64_t chunk_count_ = 0;
  // Statistics.
  std::uint64_t message_count_ = 0;
  std::uint64_t start_time_ = 0, end_time_ = 0;
  std::map<std::uint16_t, std::uint64_t> channel_counts_;
};

/// What Reader refuses a file for: the message names the file and the fault.
class FormatError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One message as a reader hands it to its callback. `data` points into the reader's
/// decompressed chunk and is valid only during the callback: copy it to keep it.
struct Message {
  std::uint16_t channel_id = 0;
  std::uint32_t sequence = 0;
  std::uint64_t log_time = 0;
  std::uint64_t publish_time = 0;
  std::span<const std::byte> data;
};

/// The Statistics record of a file.
struct Statistics {
  std::uint64_t message_count = 0;
  std::uint32_t chunk_count = 0;
  std::uint64_t message_start_time = 0, message_end_time = 0;
  std::map<std::uint16_t, std::uint64_t> channel_message_counts;
};

/// What Reader::recover found in a file read from the start.
struct Recovered {
  std::map<std::uint16_t, Schema> schemas;
  std::map<std::uint16_t, Channel> channels;
  std::uint64_t messages = 0;
  std::uint64_t chunks = 0;
  std::uint64_t end_offset = 0;  ///< where the last complete record ends
  bool complete = false;         ///< the footer and the trailing magic were reached
};

/// Reads an indexed MCAP file through its summary. Opening reads only the ends of the file
/// and the summary; for_each() reads the chunks (pread: it may run on several threads at once).
class Reader {
 public:
  /// Reads and checks the magic at both ends, the header, the footer, Data End, the summary
  /// (its CRC), the schemas, channels, statistics and chunk indexes.
  /// @throws FormatError naming the file and what is wrong; std::runtime_error when the file
  /// cannot be opened or read.
  explicit Reader(const std::string& path);
  ~Reader();
  Reader(const Reader&) = delete;
  Reader& operator=(const Reader&) = delete;

  const std::string& library() const { return library_; }
  const std::map<std::uint16_t, Schema>& schemas() const { return schemas_; }
  const std::map<std::uint16_t, Channel>& channels() const { return channels_; }
  std::optional<std::uint16_t> channel_by_topic(std::string_view topic) const;
  /// Zero counts when the file has no Statistics record.
  const Statistics& statistics() const { return statistics_; }
  std::uint64_t message_count() const { return statistics_.message_count; }
  std::size_t chunk_count() const { return chunk_indexes_.size(); }

  /// Calls f for every message (only those on only_channel, if given) in log_time order,
  /// reading the chunks through their indexes; each chunk's CRC is checked. Equal log times
  /// come chunk by chunk in the order of the chunks' start times, in file order within a chunk
  /// (so in file order for a recorder's file, whose chunks do not overlap in time).
  /// @throws FormatError naming the chunk's offset when a chunk is corrupt.
  void for_each(const std::function<void(const Message&)>& f,
                std::optional<std::uint16_t> only_channel = {}) const;

  /// Streaming read from the start, for a file cut off by a crash (no footer, no summary):
  /// calls f for every message of every complete chunk in file order and stops at the first
  /// incomplete record. @throws FormatError for a bad start or a corrupt complete chunk.
  static Recovered recover(const std::string& path, const std::function<void(const Message&)>& f);

 private:
  struct ChunkIndex {
    std::uint64_t start_time, end_time, offset, length;
    std::map<std::uint16_t, std::uint64_t> message_index_offsets;
  };
  void load();
  FormatError bad(const std::string& what) const;

  std::string path_;
  int fd_ = -1;
  std::string profile_, library_;
  std::map<std::uint16_t, Schema> schemas_;
  std::map<std::uint16_t, Channel> channels_;
  Statistics statistics_;
  std::vector<ChunkIndex> chunk_indexes_;  // sorted by start time, then offset
};

}  // namespace segway::mcap
