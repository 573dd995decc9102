#include "recorder.h"

#include <chrono>
#include <cstring>

#include <spdlog/spdlog.h>

#include "mcap/mcap.h"
#include "observe/schema.h"

namespace segway::bridge {

namespace {
/// Queued bytes, headers included: some 30 s of every topic at 5 kHz (~3 MB/s). A disk that
/// stalls longer loses samples (counted).
constexpr std::size_t kQueueBytes = std::size_t{96} << 20;
constexpr std::uint16_t kSchemaId = 1;
constexpr auto kBatchPeriod = std::chrono::milliseconds(20);
/// Each of the two buffers the DDS threads and the writer swap is made and touched at this size
/// at the start: ~10 s of the loop's topics at 1 kHz (~190 KB/s recorded), ~1.5 s of them
/// under a garbage flood. Left to grow, they grew to the largest backlog a stalled writer had
/// seen (a CPU hog, a flood): the recorder's RSS rose in steps over the soak's hour (+544 KB
/// at minute 7, +188 KB at minute 30, all of it anonymous). A backlog beyond this is given
/// back once written.
constexpr std::size_t kWorkingBytes = std::size_t{2} << 20;

void make_resident(std::vector<std::uint8_t>& buffer) {
  buffer.assign(kWorkingBytes, 0);
  buffer.clear();
}
}  // namespace

Recorder::Recorder(const std::string& path, const std::vector<observe::ChannelInfo>& channels)
    : path_(path), writer_(std::make_unique<mcap::Writer>(path)) {
  // One schema per type: Foxglove and @mcap/core look a channel's type up by its schema's name.
  std::uint16_t schema = kSchemaId;
  for (const observe::ChannelInfo& c : channels) {
    writer_->add_schema({schema, c.schema_name, "omgidl", c.schema});
    writer_->add_channel({static_cast<std::uint16_t>(c.id), schema, c.topic, "cdr", {}});
    ++schema;
  }
  make_resident(queue_);
  thread_ = std::thread([this] { run(); });
}

Recorder::~Recorder() { close(); }

void Recorder::on_sample(std::uint32_t channel, std::uint32_t sequence, std::uint64_t log_time_ns,
                         std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size) {
  const Header h{channel, sequence, log_time_ns, publish_time_ns, size};
  std::lock_guard<std::mutex> lock(mutex_);
  if (closing_) return;
  if (queue_.size() + sizeof h + size > kQueueBytes) {
    dropped_.fetch_add(1, std::memory_order_relaxed);
    return;
  }
  const auto* head = reinterpret_cast<const std::uint8_t*>(&h);
  queue_.insert(queue_.end(), head, head + sizeof h);
  queue_.insert(queue_.end(), data, data + size);
  // No wake-up per sample: the writer takes what came every kBatchPeriod (a futex wake and a
  // thread switch for each of 10 000 samples a second cost the DDS thread more than the rest).
}

void Recorder::run() {
  std::vector<std::uint8_t> batch;
  make_resident(batch);
  for (;;) {
    {
      std::unique_lock<std::mutex> lock(mutex_);
      wake_.wait_for(lock, kBatchPeriod, [this] { return closing_; });
      if (queue_.empty() && closing_) return;
      if (queue_.empty()) continue;
      batch.swap(queue_);
    }
    try {
      for (std::size_t at = 0; at < batch.size();) {
        Header h;
        std::memcpy(&h, batch.data() + at, sizeof h);
        at += sizeof h;
        writer_->write(static_cast<std::uint16_t>(h.channel), h.sequence, h.log_time, h.publish_time, batch.data() + at,
                       h.size);
        at += h.size;
        recorded_.fetch_add(1, std::memory_order_relaxed);
      }
    } catch (const std::exception& e) {
      std::lock_guard<std::mutex> lock(mutex_);
      error_ = e.what();
      closing_ = true;
      spdlog::error("segway-bridge: recording stopped: {}", e.what());
      return;
    }
    batch.clear();
    if (batch.capacity() > kWorkingBytes) {  // a backlog: give it back, keep the working size
      std::vector<std::uint8_t>().swap(batch);
      make_resident(batch);
    }
  }
}

void Recorder::close() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  wake_.notify_one();
  if (thread_.joinable()) thread_.join();
  if (!writer_) return;
  try {
    writer_->close();
  } catch (const std::exception& e) {
    std::lock_guard<std::mutex> lock(mutex_);
    if (error_.empty()) error_ = e.what();
    spdlog::error("segway-bridge: closing {}: {}", path_, e.what());
  }
}

std::uint64_t Recorder::bytes() const { return writer_ ? writer_->bytes_written() : 0; }

std::string Recorder::error() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return error_;
}

}  // namespace segway::bridge
