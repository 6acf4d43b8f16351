#include "imucal/sample_sink.hpp"

#include <algorithm>

namespace imucal {

SampleSink::~SampleSink() = default;

void SampleBuffer::on_error(std::string_view message, bool recoverable) {
  if (!recoverable) {
    if (fatal_.empty()) fatal_ = std::string(message);
    return;
  }
  ++warning_count_;
  if (warnings_.size() < 100) warnings_.emplace_back(message);
}

std::vector<Sample> select(const std::vector<Sample>& samples, SensorId id) {
  std::vector<Sample> out;
  for (const Sample& s : samples) {
    if (s.id == id) out.push_back(s);
  }
  return out;
}

}  // namespace imucal
