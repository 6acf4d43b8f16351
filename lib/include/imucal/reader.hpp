#pragma once
/// @file reader.hpp
/// Push readers: bytes in (any chunking), samples out to a SampleSink.

#include <cstddef>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/sample_sink.hpp"

namespace imucal {

/// What a channel of a channel-based source (PSP logger, headerless text) holds.
enum class ChannelRole : std::uint8_t {
  kIgnore, kTime_s, kAccelX, kAccelY, kAccelZ, kGyroX, kGyroY, kGyroZ, kMagX, kMagY, kMagZ,
  kFeatureX, kFeatureY, kFeatureZ,
};

/// Options every reader may look at; each uses what applies to its format.
struct ReaderOptions {
  /// Channel map, one role per channel (PSP, imu_tk text). Empty: the format's default.
  std::vector<ChannelRole> channels;
  /// Multiply magnetometer values by this to get gauss (CSV `--mag-unit`); 1 = gauss.
  double mag_to_gauss = 1.0;
  /// Sensor that unlabelled 3-column data holds (.mat matrices, imu_tk text); nullopt: guess.
  std::optional<SensorKind> sensor;
  /// Variable to read from a .mat file; empty: find by name.
  std::string mat_variable;
  /// Sample period assumed where the source has no time base, s (PSP V01: 0 = record index).
  double assumed_period_s = 0.0;
  /// Sensors wanted, bit per SensorKind (1 accel, 2 gyro, 4 mag); readers may skip decoding
  /// the others. Default: all.
  unsigned sensors = 7;
  /// MAVLink sources (tlog, live): keep only frames from this system / component (-1 = all).
  int mavlink_sysid = -1;
  int mavlink_compid = -1;
  /// Threads a reader may use to parse one large chunk (CSV); 0 = hardware concurrency.
  unsigned threads = 0;
  /// Size of the whole input in bytes when known (read_file sets it; 0: unknown), so that a
  /// reader can size its hints from the file, not from its first chunk.
  std::uint64_t input_bytes = 0;
  IMUCAL_EXPORT bool is_valid(std::string* why) const;
};

/// Parses a string such as "ax,ay,az,fx,fy,fz,-" into channel roles.
IMUCAL_EXPORT Expected<std::vector<ChannelRole>> parse_channel_map(std::string_view text);

/// A push reader. feed() may be called with any split of the stream; finish() marks its end
/// (a partial trailing record is reported through on_error and dropped).
class IMUCAL_EXPORT Reader {
 public:
  virtual ~Reader();
  virtual void feed(std::span<const std::byte> bytes) = 0;
  virtual void finish() = 0;
};

/// How a registry knows a reader: a stable name, a content probe, and a factory.
struct ReaderInfo {
  std::string name;  ///< "csv", "psp", "mat", "imutk_text", ...
  std::string description;
  /// True when the first bytes of a stream (up to 4 KiB) look like this format.
  bool (*probe)(std::span<const std::byte> head) = nullptr;
  /// Makes a reader that pushes into `sink` (which must outlive it).
  std::unique_ptr<Reader> (*create)(SampleSink& sink, const ReaderOptions& options) = nullptr;
};

}  // namespace imucal
