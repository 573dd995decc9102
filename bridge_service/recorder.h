#pragma once
/// @file
/// The bridge's recorder: every sample it is handed goes into an MCAP file (common/mcap:
/// zstd-compressed chunks, indexed, with a summary), on a thread of its own so that a slow disk
/// holds up neither DDS nor the live server. Channels are the live server's: `cdr` messages
/// against the `omgidl` schema of the project's IDL; `log_time` is the receive time
/// (CLOCK_REALTIME), `publish_time` the sample's own stamp.

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "bridge_node.h"

namespace segway::mcap {
class Writer;
}

namespace segway::bridge {

class Recorder : public SampleSink {
 public:
  /// Opens `path` and writes the schema and channels.
  /// @throws std::runtime_error naming the file when it cannot be written.
  Recorder(const std::string& path, const std::vector<observe::ChannelInfo>& channels);
  ~Recorder() override;

  void on_sample(std::uint32_t channel, std::uint32_t sequence, std::uint64_t log_time_ns,
                 std::uint64_t publish_time_ns, const std::uint8_t* data, std::size_t size) override;

  /// Writes what is queued, the summary and the footer, and closes the file; idempotent.
  void close();

  std::uint64_t recorded() const { return recorded_; }
  /// Samples lost because the queue was full (the disk could not keep up): 0 is the target.
  std::uint64_t dropped() const { return dropped_; }
  std::uint64_t bytes() const;
  const std::string& path() const { return path_; }
  /// The writer's error, if it stopped on one (the file is then incomplete).
  std::string error() const;

 private:
  /// A queued sample in the byte queue: this header, then `size` bytes.
  struct Header {
    std::uint32_t channel, sequence;
    std::uint64_t log_time, publish_time;
    std::uint64_t size;
  };
  void run();

  std::string path_;
  std::unique_ptr<mcap::Writer> writer_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  // The samples since the writer last took them, header and bytes one after the other. The
  // writer swaps this with its own (emptied) buffer, so after the first batches neither side
  // allocates: one vector per sample, made on the DDS thread and freed on the writer's, left
  // the recorder's RSS rising in steps over an hour (docs/faults.md, the soak). Both are made
  // resident at their working size at the start (recorder.cpp, kWorkingBytes).
  std::vector<std::uint8_t> queue_;
  bool closing_ = false;
  std::string error_;
  std::atomic<std::uint64_t> recorded_{0}, dropped_{0};
  std::thread thread_;
};

}  // namespace segway::bridge
