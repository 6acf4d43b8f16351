#pragma once
// Numbering of the sensor streams a log reader finds: instance n of a kind is the n-th stream
// of that kind seen, announced to the sink once.
#include <map>

#include "imucal/sample_sink.hpp"

namespace imucal::plugin {

template <class Key>
class StreamIds {
 public:
  /// The SensorId of stream `key` of `info.id.kind`; the first time, `info` (with its id
  /// filled in) goes to sink.on_stream().
  SensorId get(const Key& key, StreamInfo info, SampleSink& sink) {
    auto it = ids_.find(key);
    if (it != ids_.end()) return it->second;
    info.id.instance = next_[static_cast<int>(info.id.kind)]++;
    ids_.emplace(key, info.id);
    sink.on_stream(info);
    return info.id;
  }

 private:
  std::map<Key, SensorId> ids_;
  int next_[3] = {0, 0, 0};
};

}  // namespace imucal::plugin
