#include "mcap/mcap.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include <zstd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <limits>
#include <queue>
#include <tuple>

namespace segway::mcap {
namespace {

constexpr std::array<std::uint8_t, 8> kMagic{0x89, 'M', 'C', 'A', 'P', '0', '\r', '\n'};

// Record opcodes (spec, "Records").
constexpr std::uint8_t kOpHeader = 0x01, kOpFooter = 0x02, kOpSchema = 0x03, kOpChannel = 0x04,
                       kOpMessage = 0x05, kOpChunk = 0x06, kOpMessageIndex = 0x07, kOpChunkIndex = 0x08,
                       kOpStatistics = 0x0B, kOpSummaryOffset = 0x0E, kOpDataEnd = 0x0F;

constexpr std::uint64_t kRecordPrefix = 1 + 8;                   // opcode, content length
constexpr std::uint64_t kFooterRecord = kRecordPrefix + 8 + 8 + 4;  // summary start, offset start, crc
constexpr std::uint64_t kDataEndRecord = kRecordPrefix + 4;
constexpr std::uint64_t kSmallestFile = 8 + kRecordPrefix + 4 + 4 + kFooterRecord + 8;  // empty header

std::uint32_t crc32_of(const void* data, std::size_t size, std::uint32_t crc = 0) {
  return static_cast<std::uint32_t>(::crc32_z(crc, static_cast<const Bytef*>(data), size));
}

std::string hex(std::uint32_t v) {
  char s[16];
  std::snprintf(s, sizeof s, "0x%08x", v);
  return s;
}

std::string system_error() { return std::strerror(errno); }

// Little-endian serialization (spec, "Serialization") into a byte vector.
class Out {
 public:
  explicit Out(std::vector<std::uint8_t>& bytes) : b_(bytes) {}
  void u8(std::uint8_t v) { b_.push_back(v); }
  void u16(std::uint16_t v) { le(v, 2); }
  void u32(std::uint32_t v) { le(v, 4); }
  void u64(std::uint64_t v) { le(v, 8); }
  void bytes(const void* data, std::size_t size) {
    const auto* p = static_cast<const std::uint8_t*>(data);
    b_.insert(b_.end(), p, p + size);
  }
  void str(std::string_view s) {
    u32(narrow32(s.size()));
    bytes(s.data(), s.size());
  }
  // A record: its opcode and a content length that end_record() fills in.
  std::size_t begin_record(std::uint8_t opcode) {
    u8(opcode);
    u64(0);
    return b_.size();
  }
  void end_record(std::size_t content) { patch(content - 8, b_.size() - content, 8); }
  // A uint32 byte-length prefix (Map, Array) that end_length() fills in.
  std::size_t begin_length() {
    u32(0);
    return b_.size();
  }
  void end_length(std::size_t content) { patch(content - 4, narrow32(b_.size() - content), 4); }

 private:
  static std::uint32_t narrow32(std::size_t n) {
    if (n > std::numeric_limits<std::uint32_t>::max())
      throw std::invalid_argument("mcap: a string, map or array of " + std::to_string(n) + " bytes (4 GiB at most)");
    return static_cast<std::uint32_t>(n);
  }
  void le(std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
  }
  void patch(std::size_t at, std::uint64_t v, int n) {
    for (int i = 0; i < n; ++i) b_[at + static_cast<std::size_t>(i)] = static_cast<std::uint8_t>(v >> (8 * i));
  }
  std::vector<std::uint8_t>& b_;
};

// Thrown by In when a field runs past its record; the callers say which record.
struct Overrun {};

// Little-endian parsing of a bounded byte range.
class In {
 public:
  In(const std::uint8_t* data, std::size_t size) : p_(data), n_(size) {}
  std::uint8_t u8() { return *take(1); }
  std::uint16_t u16() { return static_cast<std::uint16_t>(le(2)); }
  std::uint32_t u32() { return static_cast<std::uint32_t>(le(4)); }
  std::uint64_t u64() { return le(8); }
  std::string str() {
    const std::uint32_t n = u32();
    return {reinterpret_cast<const char*>(take(n)), n};
  }
  In sub(std::uint64_t n) { return {take(n), n}; }
  const std::uint8_t* take(std::uint64_t n) {
    if (n > n_ - pos_) throw Overrun{};
    const std::uint8_t* s = p_ + pos_;
    pos_ += n;
    return s;
  }
  std::size_t left() const { return n_ - pos_; }
  std::size_t pos() const { return pos_; }

 private:
  std::uint64_t le(int n) {
    const std::uint8_t* s = take(static_cast<std::uint64_t>(n));
    std::uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | s[i];
    return v;
  }
  const std::uint8_t* p_;
  std::size_t n_;
  std::size_t pos_ = 0;
};

// The next record of `in`: false at its end; Overrun when the record is incomplete.
bool next_record(In& in, std::uint8_t& opcode, In& content) {
  if (in.left() == 0) return false;
  opcode = in.u8();
  const std::uint64_t length = in.u64();
  content = in.sub(length);
  return true;
}

// Map<uint16, uint64>: the Statistics' message counts, a Chunk Index's message index offsets.
void put_map(Out& out, const std::map<std::uint16_t, std::uint64_t>& map) {
  const auto m = out.begin_length();
  for (const auto& [key, value] : map) {
    out.u16(key);
    out.u64(value);
  }
  out.end_length(m);
}

std::map<std::uint16_t, std::uint64_t> parse_map(In& in) {
  std::map<std::uint16_t, std::uint64_t> map;
  for (In m = in.sub(in.u32()); m.left() > 0;) {
    const std::uint16_t key = m.u16();
    map[key] = m.u64();
  }
  return map;
}

void put_schema(Out& out, const Schema& s) {
  const auto r = out.begin_record(kOpSchema);
  out.u16(s.id);
  out.str(s.name);
  out.str(s.encoding);
  out.str(s.data);  // uint32 length-prefixed bytes: the same layout as a String
  out.end_record(r);
}

void put_channel(Out& out, const Channel& c) {
  const auto r = out.begin_record(kOpChannel);
  out.u16(c.id);
  out.u16(c.schema_id);
  out.str(c.topic);
  out.str(c.message_encoding);
  const auto m = out.begin_length();
  for (const auto& [key, value] : c.metadata) {
    out.str(key);
    out.str(value);
  }
  out.end_length(m);
  out.end_record(r);
}

Schema parse_schema(In in) {
  Schema s;
  s.id = in.u16();
  s.name = in.str();
  s.encoding = in.str();
  s.data = in.str();
  return s;
}

Channel parse_channel(In in) {
  Channel c;
  c.id = in.u16();
  c.schema_id = in.u16();
  c.topic = in.str();
  c.message_encoding = in.str();
  In map = in.sub(in.u32());
  while (map.left() > 0) {
    std::string key = map.str();
    c.metadata[std::move(key)] = map.str();
  }
  return c;
}

Message parse_message(In in) {
  Message m;
  m.channel_id = in.u16();
  m.sequence = in.u32();
  m.log_time = in.u64();
  m.publish_time = in.u64();
  const std::size_t n = in.left();
  m.data = {reinterpret_cast<const std::byte*>(in.take(n)), n};
  return m;
}

// Reads exactly [offset, offset + size) of the file; false at an early end of file.
bool read_at(int fd, const std::string& path, std::uint64_t offset, std::uint64_t size, std::vector<std::uint8_t>& out) {
  out.resize(size);
  std::uint64_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, out.data() + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw std::runtime_error("mcap: reading " + path + ": " + system_error());
    if (n == 0) return false;
    done += static_cast<std::uint64_t>(n);
  }
  return true;
}

std::uint64_t file_size(int fd, const std::string& path) {
  struct stat st {};
  if (::fstat(fd, &st) != 0) throw std::runtime_error("mcap: " + path + ": " + system_error());
  return static_cast<std::uint64_t>(st.st_size);
}

int open_file(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw std::runtime_error("mcap: cannot open " + path + ": " + system_error());
  return fd;
}

struct FdCloser {
  int fd;
  ~FdCloser() { ::close(fd); }
};

// Where the records after the leading magic stop being complete: what a streaming reader of a
// cut-off file gets.
std::uint64_t end_of_complete_records(int fd, const std::string& path, std::uint64_t size) {
  std::uint64_t at = kMagic.size();
  if (size < at) return 0;
  std::vector<std::uint8_t> prefix;
  while (size - at >= kRecordPrefix && read_at(fd, path, at, kRecordPrefix, prefix)) {
    In in(prefix.data(), prefix.size());
    in.u8();
    const std::uint64_t length = in.u64();
    if (length > size - at - kRecordPrefix) break;
    at += kRecordPrefix + length;
  }
  return at;
}

// A chunk record's content (after opcode and length) -> its records, decompressed and checked.
std::shared_ptr<const std::vector<std::uint8_t>> chunk_records(In content, const std::string& where) {
  std::uint64_t uncompressed_size = 0;
  std::uint32_t crc = 0;
  std::string compression;
  In records(nullptr, 0);
  try {
    content.u64();  // message_start_time
    content.u64();  // message_end_time
    uncompressed_size = content.u64();
    crc = content.u32();
    compression = content.str();
    records = content.sub(content.u64());
  } catch (const Overrun&) {
    throw FormatError(where + ": malformed chunk record");
  }
  const std::size_t stored = records.left();
  const std::uint8_t* src = records.take(stored);
  auto out = std::make_shared<std::vector<std::uint8_t>>();
  if (compression.empty()) {
    if (stored != uncompressed_size)
      throw FormatError(where + ": " + std::to_string(stored) + " bytes of records, the chunk says " +
                        std::to_string(uncompressed_size));
    out->assign(src, src + stored);
  } else if (compression == "zstd") {
    const unsigned long long frame = ZSTD_getFrameContentSize(src, stored);
    if (frame == ZSTD_CONTENTSIZE_ERROR) throw FormatError(where + ": zstd: not a zstd frame");
    if (frame != ZSTD_CONTENTSIZE_UNKNOWN && frame != uncompressed_size)
      throw FormatError(where + ": the zstd frame holds " + std::to_string(frame) + " bytes, the chunk says " +
                        std::to_string(uncompressed_size));
    out->resize(uncompressed_size);
    const std::size_t n = ZSTD_decompress(out->data(), out->size(), src, stored);
    if (ZSTD_isError(n)) throw FormatError(where + ": zstd: " + ZSTD_getErrorName(n));
    if (n != uncompressed_size)
      throw FormatError(where + ": decompressed to " + std::to_string(n) + " bytes, the chunk says " +
                        std::to_string(uncompressed_size));
  } else {
    throw FormatError(where + ": unsupported compression '" + compression + "'");
  }
  if (crc != 0) {
    const std::uint32_t actual = crc32_of(out->data(), out->size());
    if (actual != crc)
      throw FormatError(where + ": CRC mismatch (the records' CRC32 is " + hex(actual) + ", the chunk says " + hex(crc) +
                        ")");
  }
  return out;
}

// Calls f(opcode, content) for each record of a decoded chunk.
template <class F>
void for_each_record(const std::vector<std::uint8_t>& records, const std::string& where, F&& f) {
  In in(records.data(), records.size());
  std::uint8_t opcode = 0;
  In content(nullptr, 0);
  for (;;) {
    const std::size_t at = in.pos();
    try {
      if (!next_record(in, opcode, content)) return;
      f(opcode, content);
    } catch (const Overrun&) {
      throw FormatError(where + ": malformed record at offset " + std::to_string(at) + " of its records");
    }
  }
}

}  // namespace

// ---------------------------------------------------------------------------------------------
// Writer

void Writer::ZstdFree::operator()(void* cctx) const { ZSTD_freeCCtx(static_cast<ZSTD_CCtx*>(cctx)); }

Writer::Writer(const std::string& path, WriterOptions options)
    : path_(path), options_(std::move(options)), file_(std::fopen(path.c_str(), "wb")) {
  if (!file_) throw std::runtime_error("mcap: cannot create " + path + ": " + system_error());
  // Room for ~10 000 chunks' index records (hours of the loop), made and touched at once: a
  // doubling buffer stepped the heap up by hundreds of KB at each doubling, and untouched room
  // became resident a page at a time as the index grew (the soak's hour: 1 482 chunks, 159 KB).
  // The whole MiB is resident from the start, and the writer's memory stays flat until then.
  chunk_indexes_.assign(std::size_t{1} << 20, 0);
  chunk_indexes_.clear();
  if (options_.compress) {
    zstd_.reset(ZSTD_createCCtx());
    if (!zstd_) fail("zstd: cannot create a compression context");
  }
  std::vector<std::uint8_t> b;
  Out out(b);
  out.bytes(kMagic.data(), kMagic.size());
  const auto r = out.begin_record(kOpHeader);
  out.str(options_.profile);
  out.str(options_.library);
  out.end_record(r);
  write_out(b);
}

Writer::~Writer() {
  try {
    close();
  } catch (...) {  // nothing to tell a destructor's caller; the file is closed below regardless
  }
}

void Writer::fail(const std::string& what) const { throw std::runtime_error("mcap: " + path_ + ": " + what); }

void Writer::write_out(const void* data, std::size_t size) {
  if (std::fwrite(data, 1, size, file_.get()) != size) {
    failed_ = true;
    fail("write failed: " + system_error());
  }
  offset_ += size;
  data_crc_ = crc32_of(data, size, data_crc_);
}

void Writer::check_open(const char* what) const {
  if (failed_) fail(std::string(what) + " after an earlier write failed");
  if (closed_) fail(std::string(what) + " after close()");
}

void Writer::add_schema(const Schema& schema) {
  check_open("add_schema");
  if (schema.id == 0) throw std::invalid_argument("mcap: schema '" + schema.name + "': id 0 is reserved (no schema)");
  if (schemas_.contains(schema.id))
    throw std::invalid_argument("mcap: schema id " + std::to_string(schema.id) + " ('" + schema.name + "') added twice");
  std::vector<std::uint8_t> b;
  Out out(b);
  put_schema(out, schema);
  write_out(b);
  schemas_.emplace(schema.id, schema);
}

void Writer::add_channel(const Channel& channel) {
  check_open("add_channel");
  const std::string name = "channel id " + std::to_string(channel.id) + " ('" + channel.topic + "')";
  if (channels_.contains(channel.id)) throw std::invalid_argument("mcap: " + name + " added twice");
  if (channel.schema_id != 0 && !schemas_.contains(channel.schema_id))
    throw std::invalid_argument("mcap: " + name + " names schema id " + std::to_string(channel.schema_id) +
                                ", which was not added");
  std::vector<std::uint8_t> b;
  Out out(b);
  put_channel(out, channel);
  write_out(b);
  channels_.emplace(channel.id, channel);
}

void Writer::write(std::uint16_t channel_id, std::uint32_t sequence, std::uint64_t log_time,
                   std::uint64_t publish_time, const void* data, std::size_t size) {
  check_open("write");
  if (!channels_.contains(channel_id))
    throw std::invalid_argument("mcap: " + path_ + ": a message on channel id " + std::to_string(channel_id) +
                                ", which was not added");
  chunk_start_time_ = chunk_.empty() ? log_time : std::min(chunk_start_time_, log_time);
  chunk_end_time_ = chunk_.empty() ? log_time : std::max(chunk_end_time_, log_time);
  chunk_message_index_[channel_id].emplace_back(log_time, chunk_.size());
  Out out(chunk_);
  const auto r = out.begin_record(kOpMessage);
  out.u16(channel_id);
  out.u32(sequence);
  out.u64(log_time);
  out.u64(publish_time);
  out.bytes(data, size);
  out.end_record(r);

  start_time_ = message_count_ == 0 ? log_time : std::min(start_time_, log_time);
  end_time_ = message_count_ == 0 ? log_time : std::max(end_time_, log_time);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= options_.chunk_size) flush_chunk();
}

// Writes the open chunk and its message indexes, and hands them to the kernel at once, so that a
// crash loses only the chunk after it.
void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  const std::uint32_t crc = crc32_of(chunk_.data(), chunk_.size());
  const std::uint8_t* records = chunk_.data();
  std::size_t records_size = chunk_.size();
  const std::string_view compression = options_.compress ? "zstd" : "";
  if (options_.compress) {
    compressed_.resize(ZSTD_compressBound(chunk_.size()));
    const std::size_t n = ZSTD_compressCCtx(static_cast<ZSTD_CCtx*>(zstd_.get()), compressed_.data(),
                                            compressed_.size(), chunk_.data(), chunk_.size(), options_.zstd_level);
    if (ZSTD_isError(n)) fail(std::string("zstd: ") + ZSTD_getErrorName(n));
    records = compressed_.data();
    records_size = n;
  }
  const std::uint64_t chunk_offset = offset_;
  scratch_.clear();
  Out out(scratch_);
  out.u8(kOpChunk);
  out.u64(8 + 8 + 8 + 4 + 4 + compression.size() + 8 + records_size);
  out.u64(chunk_start_time_);
  out.u64(chunk_end_time_);
  out.u64(chunk_.size());
  out.u32(crc);
  out.str(compression);
  out.u64(records_size);
  write_out(scratch_);
  write_out(records, records_size);
  const std::uint64_t chunk_length = offset_ - chunk_offset;

  // The message indexes (into scratch_) and, as each is placed, the chunk's Chunk Index record
  // for the summary (into chunk_indexes_), which points at them.
  const std::uint64_t message_index_offset = offset_;
  scratch_.clear();
  Out index(chunk_indexes_);
  const auto record = index.begin_record(kOpChunkIndex);
  index.u64(chunk_start_time_);
  index.u64(chunk_end_time_);
  index.u64(chunk_offset);
  index.u64(chunk_length);
  const auto map = index.begin_length();
  for (const auto& [channel, entries] : chunk_message_index_) {
    if (entries.empty()) continue;
    index.u16(channel);
    index.u64(message_index_offset + scratch_.size());
    const auto r = out.begin_record(kOpMessageIndex);
    out.u16(channel);
    const auto a = out.begin_length();
    for (const auto& [log_time, at] : entries) {
      out.u64(log_time);
      out.u64(at);
    }
    out.end_length(a);
    out.end_record(r);
  }
  index.end_length(map);
  index.u64(scratch_.size());
  index.str(compression);
  index.u64(records_size);
  index.u64(chunk_.size());
  index.end_record(record);
  ++chunk_count_;
  write_out(scratch_);
  chunk_.clear();
  for (auto& [channel, entries] : chunk_message_index_) entries.clear();  // keeps their capacity
  if (std::fflush(file_.get()) != 0) {
    failed_ = true;
    fail("write failed: " + system_error());
  }
}

void Writer::close() {
  if (closed_ || failed_) return;
  closed_ = true;
  flush_chunk();
  std::vector<std::uint8_t> b;
  Out out(b);
  const auto end = out.begin_record(kOpDataEnd);
  out.u32(data_crc_);  // of every byte before this record
  out.end_record(end);
  write_out(b);

  // The summary, grouped by opcode, one Summary Offset per group; the footer; the magic.
  const std::uint64_t summary_start = offset_;
  b.clear();
  struct Group {
    std::uint8_t opcode;
    std::uint64_t start, length;
  };
  std::vector<Group> groups;
  const auto group = [&](std::uint8_t opcode, const auto& body) {
    const std::size_t before = b.size();
    body();
    if (b.size() > before) groups.push_back({opcode, summary_start + before, b.size() - before});
  };
  group(kOpSchema, [&] {
    for (const auto& [id, schema] : schemas_) put_schema(out, schema);
  });
  group(kOpChannel, [&] {
    for (const auto& [id, channel] : channels_) put_channel(out, channel);
  });
  group(kOpStatistics, [&] {
    const auto r = out.begin_record(kOpStatistics);
    out.u64(message_count_);
    out.u16(static_cast<std::uint16_t>(schemas_.size()));  // ids 1..65535
    out.u32(static_cast<std::uint32_t>(channels_.size()));
    out.u32(0);  // attachments
    out.u32(0);  // metadata
    out.u32(static_cast<std::uint32_t>(chunk_count_));
    out.u64(start_time_);
    out.u64(end_time_);
    put_map(out, channel_counts_);
    out.end_record(r);
  });
  group(kOpChunkIndex, [&] { out.bytes(chunk_indexes_.data(), chunk_indexes_.size()); });
  const std::uint64_t summary_offset_start = summary_start + b.size();
  for (const Group& g : groups) {
    const auto r = out.begin_record(kOpSummaryOffset);
    out.u8(g.opcode);
    out.u64(g.start);
    out.u64(g.length);
    out.end_record(r);
  }
  out.u8(kOpFooter);
  out.u64(8 + 8 + 4);
  out.u64(summary_start);
  out.u64(summary_offset_start);
  out.u32(crc32_of(b.data(), b.size()));  // from the summary's start through summary_offset_start
  out.bytes(kMagic.data(), kMagic.size());
  write_out(b);
  if (std::fclose(file_.release()) != 0) {
    failed_ = true;
    fail("close failed: " + system_error());
  }
}

// ---------------------------------------------------------------------------------------------
// Reader

Reader::Reader(const std::string& path) : path_(path), fd_(open_file(path)) {
  try {
    load();
  } catch (...) {
    ::close(fd_);
    throw;
  }
}

Reader::~Reader() { ::close(fd_); }

FormatError Reader::bad(const std::string& what) const { return FormatError("mcap: " + path_ + ": " + what); }

void Reader::load() {
  const std::uint64_t size = file_size(fd_, path_);
  if (size == 0) throw bad("empty file (0 bytes), not an MCAP file");
  std::vector<std::uint8_t> b;
  read_at(fd_, path_, 0, std::min<std::uint64_t>(size, kMagic.size()), b);
  if (!std::equal(b.begin(), b.end(), kMagic.begin())) throw bad("not an MCAP file (bad magic)");
  if (size < kSmallestFile || !read_at(fd_, path_, size - kMagic.size(), kMagic.size(), b) ||
      !std::equal(kMagic.begin(), kMagic.end(), b.begin()))
    throw bad("truncated: no footer/summary (the file does not end in the MCAP magic); the complete chunks up to offset " +
              std::to_string(end_of_complete_records(fd_, path_, size)) +
              " may be recovered with a streaming reader (Reader::recover)");
  const std::uint64_t footer_at = size - kFooterRecord - kMagic.size();

  // The header: after the magic, before the footer.
  read_at(fd_, path_, kMagic.size(), kRecordPrefix, b);
  In prefix(b.data(), b.size());
  const std::uint8_t header_op = prefix.u8();
  const std::uint64_t header_length = prefix.u64();
  if (header_op != kOpHeader || header_length > footer_at - kMagic.size() - kRecordPrefix)
    throw bad("no Header record after the magic");
  const std::uint64_t header_end = kMagic.size() + kRecordPrefix + header_length;
  read_at(fd_, path_, kMagic.size() + kRecordPrefix, header_length, b);
  try {
    In header(b.data(), b.size());
    profile_ = header.str();
    library_ = header.str();
  } catch (const Overrun&) {
    throw bad("malformed Header record");
  }

  // The footer, then Data End, the summary and the footer's prefix in one read.
  read_at(fd_, path_, footer_at, kFooterRecord, b);
  In footer(b.data(), b.size());
  if (footer.u8() != kOpFooter || footer.u64() != kFooterRecord - kRecordPrefix)
    throw bad("truncated or corrupt: no Footer record before the trailing magic (at offset " + std::to_string(footer_at) +
              ")");
  const std::uint64_t summary_start = footer.u64();
  footer.u64();  // summary_offset_start: the reader reads the whole summary, it does not seek in it
  const std::uint32_t summary_crc = footer.u32();
  if (summary_start == 0)
    throw bad("not indexed: the footer names no summary section; the chunks may be read with a streaming reader "
              "(Reader::recover)");
  if (summary_start < header_end + kDataEndRecord || summary_start > footer_at)
    throw bad("the footer's summary_start " + std::to_string(summary_start) + " lies outside the file's middle (" +
              std::to_string(header_end + kDataEndRecord) + ".." + std::to_string(footer_at) + ")");
  const std::uint64_t summary_end = footer_at + kRecordPrefix + 8 + 8;  // the CRC covers the footer's fields too
  read_at(fd_, path_, summary_start - kDataEndRecord, summary_end - (summary_start - kDataEndRecord), b);
  if (b[0] != kOpDataEnd || In(b.data() + 1, 8).u64() != kDataEndRecord - kRecordPrefix)
    throw bad("no Data End record before the summary at offset " + std::to_string(summary_start));
  if (summary_crc != 0) {
    const std::uint32_t actual = crc32_of(b.data() + kDataEndRecord, b.size() - kDataEndRecord);
    if (actual != summary_crc)
      throw bad("summary CRC mismatch (the summary's CRC32 is " + hex(actual) + ", the footer says " + hex(summary_crc) +
                ")");
  }

  In summary(b.data() + kDataEndRecord, footer_at - summary_start);
  std::uint8_t opcode = 0;
  In content(nullptr, 0);
  for (;;) {
    const std::uint64_t at = summary_start + summary.pos();
    try {
      if (!next_record(summary, opcode, content)) break;
      if (opcode == kOpSchema) {
        Schema s = parse_schema(content);
        if (s.id != 0) schemas_[s.id] = std::move(s);
      } else if (opcode == kOpChannel) {
        Channel c = parse_channel(content);
        channels_[c.id] = std::move(c);
      } else if (opcode == kOpStatistics) {
        Statistics& s = statistics_;
        s.message_count = content.u64();
        content.take(2 + 4 + 4 + 4);  // schema, channel, attachment, metadata counts
        s.chunk_count = content.u32();
        s.message_start_time = content.u64();
        s.message_end_time = content.u64();
        s.channel_message_counts = parse_map(content);
      } else if (opcode == kOpChunkIndex) {
        ChunkIndex c{};
        c.start_time = content.u64();
        c.end_time = content.u64();
        c.offset = content.u64();
        c.length = content.u64();
        c.message_index_offsets = parse_map(content);
        if (c.offset < header_end || c.length > summary_start - c.offset)
          throw bad("the chunk index at offset " + std::to_string(at) + " names a chunk (offset " +
                    std::to_string(c.offset) + ", " + std::to_string(c.length) + " bytes) outside the data section");
        chunk_indexes_.push_back(std::move(c));
      }  // other records (Summary Offset, attachment and metadata indexes, unknown ones): not needed
    } catch (const Overrun&) {
      throw bad("malformed summary record (opcode " + std::to_string(opcode) + ") at offset " + std::to_string(at));
    }
  }
  std::stable_sort(chunk_indexes_.begin(), chunk_indexes_.end(), [](const ChunkIndex& a, const ChunkIndex& c) {
    return std::tie(a.start_time, a.offset) < std::tie(c.start_time, c.offset);
  });
}

std::optional<std::uint16_t> Reader::channel_by_topic(std::string_view topic) const {
  for (const auto& [id, channel] : channels_)
    if (channel.topic == topic) return id;
  return std::nullopt;
}

void Reader::for_each(const std::function<void(const Message&)>& f, std::optional<std::uint16_t> only_channel) const {
  // The messages of the chunks read so far that are not yet due, earliest log time first. A
  // chunk's buffer lives as long as a message of it is pending; chunks that do not overlap in
  // time (a recorder's) are read one at a time.
  struct Pending {
    Message message;
    std::uint64_t order;  // file order, for equal log times
    std::shared_ptr<const std::vector<std::uint8_t>> chunk;
  };
  const auto later = [](const Pending& a, const Pending& b) {
    return std::tie(a.message.log_time, a.order) > std::tie(b.message.log_time, b.order);
  };
  std::priority_queue<Pending, std::vector<Pending>, decltype(later)> pending(later);
  std::uint64_t order = 0;
  std::vector<std::uint8_t> raw;
  for (std::size_t i = 0; i < chunk_indexes_.size(); ++i) {
    const ChunkIndex& c = chunk_indexes_[i];
    const bool wanted = !only_channel || c.message_index_offsets.empty() || c.message_index_offsets.contains(*only_channel);
    if (wanted) {
      const std::string where = "mcap: " + path_ + ": chunk at offset " + std::to_string(c.offset);
      if (!read_at(fd_, path_, c.offset, c.length, raw)) throw FormatError(where + ": runs past the end of the file");
      In record(raw.data(), raw.size());
      try {
        if (record.u8() != kOpChunk || record.u64() != c.length - kRecordPrefix) throw Overrun{};
      } catch (const Overrun&) {
        throw FormatError(where + ": no chunk record of the indexed length there");
      }
      const auto records = chunk_records(record, where);
      for_each_record(*records, where, [&](std::uint8_t opcode, In content) {
        if (opcode != kOpMessage) return;
        const Message m = parse_message(content);
        if (!only_channel || m.channel_id == *only_channel) pending.push({m, order++, records});
      });
    }
    const std::uint64_t next_start = i + 1 < chunk_indexes_.size() ? chunk_indexes_[i + 1].start_time
                                                                   : std::numeric_limits<std::uint64_t>::max();
    while (!pending.empty() && pending.top().message.log_time <= next_start) {
      f(pending.top().message);
      pending.pop();
    }
  }
}

Recovered Reader::recover(const std::string& path, const std::function<void(const Message&)>& f) {
  const FdCloser fd{open_file(path)};
  const std::uint64_t size = file_size(fd.fd, path);
  const std::string name = "mcap: " + path + ": ";
  std::vector<std::uint8_t> b;
  if (!read_at(fd.fd, path, 0, kMagic.size(), b) || !std::equal(kMagic.begin(), kMagic.end(), b.begin()))
    throw FormatError(name + (size == 0 ? "empty file (0 bytes), not an MCAP file" : "not an MCAP file (bad magic)"));
  Recovered r;
  r.end_offset = kMagic.size();
  const auto take = [&](std::uint8_t opcode, In content) {
    if (opcode == kOpSchema) {
      Schema s = parse_schema(content);
      r.schemas[s.id] = std::move(s);
    } else if (opcode == kOpChannel) {
      Channel c = parse_channel(content);
      r.channels[c.id] = std::move(c);
    } else if (opcode == kOpMessage) {
      f(parse_message(content));
      ++r.messages;
    }
  };
  bool in_summary = false;  // after Data End: the summary repeats schemas and channels, nothing new
  while (size - r.end_offset >= kRecordPrefix && read_at(fd.fd, path, r.end_offset, kRecordPrefix, b)) {
    In prefix(b.data(), b.size());
    const std::uint8_t opcode = prefix.u8();
    const std::uint64_t length = prefix.u64();
    if (length > size - r.end_offset - kRecordPrefix) break;  // cut off here
    const std::string where = name + "record at offset " + std::to_string(r.end_offset);
    read_at(fd.fd, path, r.end_offset + kRecordPrefix, length, b);
    In content(b.data(), b.size());
    if (opcode == kOpChunk) {
      for_each_record(*chunk_records(content, name + "chunk at offset " + std::to_string(r.end_offset)), where, take);
      ++r.chunks;
    } else if (!in_summary) {
      try {
        take(opcode, content);
      } catch (const Overrun&) {
        throw FormatError(where + ": malformed record (opcode " + std::to_string(opcode) + ")");
      }
    }
    in_summary = in_summary || opcode == kOpDataEnd;
    r.end_offset += kRecordPrefix + length;
    if (opcode == kOpFooter) {
      r.complete = read_at(fd.fd, path, r.end_offset, kMagic.size(), b) &&
                   std::equal(kMagic.begin(), kMagic.end(), b.begin());
      break;
    }
  }
  return r;
}

}  // namespace segway::mcap
