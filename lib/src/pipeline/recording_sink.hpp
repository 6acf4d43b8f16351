#pragma once
// The sink the read stage fills: each stream's samples in their own vector as they arrive (no
// regrouping), or only running statistics when samples are not kept (memory stays flat).

#include <map>
#include <span>
#include <utility>
#include <vector>

#include "imucal/pipeline.hpp"

namespace imucal::detail {

class RecordingSink final : public SampleBuffer {
 public:
  explicit RecordingSink(bool keep) : keep_(keep) {}
  void on_sample(const Sample& s) override { add(s); }
  void on_samples(std::span<const Sample> v) override {
    for (const Sample& s : v) add(s);
  }
  void on_size_hint(std::size_t n) override { hint_ = n; }
  std::map<StreamKey, std::vector<Sample>>& streams() { return streams_; }
  std::map<StreamKey, StreamSummary>& summaries() { return summaries_; }
  std::size_t count() const { return count_; }

 private:
  // Interleaved topics switch stream every sample: a short list of recent ones beats a map.
  template <class T>
  T& slot(std::map<StreamKey, T>& all, std::vector<std::pair<StreamKey, T*>>& recent, const StreamKey& k) {
    for (auto& [key, p] : recent)
      if (key == k) return *p;
    T* p = &all[k];
    if (recent.size() < 16) recent.emplace_back(k, p);
    return *p;
  }
  void add(const Sample& s) {
    ++count_;
    const StreamKey k = stream_key(s.id);
    if (!keep_) {
      slot(summaries_, recent_summaries_, k).add(s);
      return;
    }
    std::vector<Sample>& v = slot(streams_, recent_streams_, k);
    if (v.empty() && hint_ > 0) v.reserve(hint_);
    v.push_back(s);
  }
  bool keep_;
  std::size_t hint_ = 0, count_ = 0;
  std::map<StreamKey, std::vector<Sample>> streams_;
  std::map<StreamKey, StreamSummary> summaries_;
  std::vector<std::pair<StreamKey, std::vector<Sample>*>> recent_streams_;
  std::vector<std::pair<StreamKey, StreamSummary*>> recent_summaries_;
};

}  // namespace imucal::detail
