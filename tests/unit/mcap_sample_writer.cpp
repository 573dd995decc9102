// Writes a sample MCAP file through segway::mcap for the check with the field's own reader
// (tests/clients/mcap_check.mjs, ctest McapFileOpensInTheFieldsReader): 10 000 messages on three
// channels (6000 states, 3000 commands in OMG IDL + CDR, 1000 JSON statuses) in many chunks.
// --flip-byte-in-chunk K and --truncate PERCENT then spoil the file, for the case that shows
// the check can fail (McapFieldsReaderRefusesABrokenFile).
//
//   mcap_sample_writer OUT [--uncompressed] [--chunk-size BYTES] [--flip-byte-in-chunk K] [--truncate PERCENT]
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <exception>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "mcap/mcap.h"

namespace {

// CDR, little endian: the encapsulation header, then the fields (8-byte aligned here already).
template <class... T>
std::vector<unsigned char> cdr(T... fields) {
  std::vector<unsigned char> b{0x00, 0x01, 0x00, 0x00};
  const auto put = [&](const auto& v) {
    const auto* p = reinterpret_cast<const unsigned char*>(&v);
    b.insert(b.end(), p, p + sizeof v);
  };
  (put(fields), ...);
  return b;
}

std::uint64_t le64(const std::vector<char>& b, std::size_t at) {
  std::uint64_t v = 0;
  for (int i = 7; i >= 0; --i) v = (v << 8) | static_cast<unsigned char>(b[at + static_cast<std::size_t>(i)]);
  return v;
}

// Flips a bit in the middle of the k-th chunk record (0-based).
void flip_byte_in_chunk(const std::string& path, int k) {
  std::ifstream in(path, std::ios::binary);
  std::vector<char> b{std::istreambuf_iterator<char>(in), {}};
  in.close();
  for (std::size_t at = 8; at + 9 <= b.size() && b[at] != 0x0F; at += 9 + le64(b, at + 1)) {
    if (b[at] == 0x06 && k-- == 0) {
      const std::size_t middle = at + (9 + le64(b, at + 1)) / 2;
      b[middle] = static_cast<char>(b[middle] ^ 0x10);
      std::ofstream(path, std::ios::binary | std::ios::trunc).write(b.data(), static_cast<std::streamsize>(b.size()));
      std::printf("flipped a bit at offset %zu, in the chunk at offset %zu\n", middle, at);
      return;
    }
  }
  throw std::runtime_error(path + " has fewer chunks than --flip-byte-in-chunk asks");
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) {
    std::fprintf(stderr, "usage: %s OUT [--uncompressed] [--chunk-size BYTES] [--flip-byte-in-chunk K] [--truncate PERCENT]\n",
                 argv[0]);
    return 2;
  }
  const std::string path = argv[1];
  segway::mcap::WriterOptions options;
  options.chunk_size = 16384;
  int flip = -1;
  int truncate = 0;
  for (int i = 2; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--uncompressed") options.compress = false;
    else if (a == "--chunk-size" && i + 1 < argc) options.chunk_size = std::stoul(argv[++i]);
    else if (a == "--flip-byte-in-chunk" && i + 1 < argc) flip = std::stoi(argv[++i]);
    else if (a == "--truncate" && i + 1 < argc) truncate = std::stoi(argv[++i]);
    else {
      std::fprintf(stderr, "%s: unknown argument %s\n", argv[0], a.c_str());
      return 2;
    }
  }
  try {
    segway::mcap::Writer w(path, options);
    w.add_schema({1, "segway::State", "omgidl",
                  "module segway { struct State { unsigned long long t_ns; double x[6]; }; };"});
    w.add_schema({2, "segway::Command", "omgidl",
                  "module segway { struct Command { unsigned long long t_ns; double u; }; };"});
    w.add_schema({3, "segway.SupervisorStatus", "jsonschema",
                  R"({"type":"object","properties":{"mode":{"type":"string"},"margin":{"type":"number"}}})"});
    w.add_channel({1, 1, "rt/segway/state", "cdr", {{"qos", "best_effort"}}});
    w.add_channel({2, 2, "rt/segway/command", "cdr", {}});
    w.add_channel({3, 3, "rt/segway/supervisor_status", "json", {}});
    std::uint32_t seq[4] = {};
    for (std::uint64_t i = 0; i < 10000; ++i) {
      const std::uint64_t t = 1'700'000'000'000'000'000ULL + i * 100'000;  // 10 kHz in all
      const double s = static_cast<double>(i) * 1e-4;
      if (i % 10 < 6) {
        const auto b = cdr(t, s, 0.1 * s, 0.01 * s, -s, 0.5, 0.25);
        w.write(1, seq[1]++, t, t - 20'000, b.data(), b.size());
      } else if (i % 10 < 9) {
        const auto b = cdr(t, -0.3 * s);
        w.write(2, seq[2]++, t, t - 15'000, b.data(), b.size());
      } else {
        const std::string j = R"({"mode":"NORMAL","margin":)" + std::to_string(1.0 - s) + "}";
        w.write(3, seq[3]++, t, t, j.data(), j.size());
      }
    }
    w.close();
    std::printf("wrote %s: %llu messages in %llu %s chunks, %llu bytes\n", path.c_str(),
                static_cast<unsigned long long>(w.messages()), static_cast<unsigned long long>(w.chunks()),
                options.compress ? "zstd" : "uncompressed", static_cast<unsigned long long>(w.bytes_written()));
    if (flip >= 0) flip_byte_in_chunk(path, flip);
    if (truncate > 0) {
      const auto size = std::filesystem::file_size(path) * static_cast<std::uintmax_t>(truncate) / 100;
      std::filesystem::resize_file(path, size);
      std::printf("truncated to %d %% (%ju bytes)\n", truncate, size);
    }
  } catch (const std::exception& e) {
    std::fprintf(stderr, "%s\n", e.what());
    return 1;
  }
  return 0;
}
