#include "plugins/readers/psp/psp.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <string>

#include "imucal/registry.hpp"

namespace imucal {
namespace {

int element_size(int type) {
  switch (type) {
    case 1: return 8;
    case 2: return 4;
    case 3: case 4: return 4;
    case 5: case 6: return 2;
    case 7: case 8: case 9: return 1;
    default: return 0;
  }
}

double element(const std::byte* p, int type) {
  switch (type) {
    case 1: { double v; std::memcpy(&v, p, 8); return v; }
    case 2: { float v; std::memcpy(&v, p, 4); return v; }
    case 3: { std::int32_t v; std::memcpy(&v, p, 4); return v; }
    case 4: { std::uint32_t v; std::memcpy(&v, p, 4); return v; }
    case 5: { std::int16_t v; std::memcpy(&v, p, 2); return v; }
    case 6: { std::uint16_t v; std::memcpy(&v, p, 2); return v; }
    case 7: return static_cast<double>(static_cast<std::int8_t>(*p));
    default: return static_cast<double>(static_cast<std::uint8_t>(*p));
  }
}

class PspReader final : public Reader {
 public:
  PspReader(SampleSink& sink, const ReaderOptions& o) : sink_(sink), opt_(o) {}

  void feed(std::span<const std::byte> bytes) override {
    if (failed_) return;
    constexpr std::size_t kSlice = 1 << 20;  // memory stays flat however large the file
    for (std::size_t i = 0; i < bytes.size() && !failed_; i += kSlice) {
      const auto part = bytes.subspan(i, std::min(kSlice, bytes.size() - i));
      buf_.insert(buf_.end(), part.begin(), part.end());
      consume();
    }
  }

  void finish() override {
    if (failed_) return;
    if (!header_done_) {
      fail("truncated header (" + std::to_string(buf_.size()) + " bytes)");
      return;
    }
    if (buf_.size() - off_ > 0) {
      sink_.on_error("byte " + std::to_string(consumed_) +
                         ": truncated last record (" + std::to_string(buf_.size() - off_) + " of " +
                         std::to_string(stride_) + " bytes); dropped",
                     true);
    }
    if (records_ == 0) fail("no complete record after the header");
  }

 private:
  void fail(const std::string& why) {
    failed_ = true;
    sink_.on_error(why, false);
  }

  void consume() {
    if (!header_done_) {
      if (buf_.size() < 16) return;
      const char* c = reinterpret_cast<const char*>(buf_.data());
      if (std::memcmp(c, "MWLOG", 5) != 0) {
        fail("byte 0: not a PSP binary_logger file (no MWLOG token)");
        return;
      }
      v01_ = c[5] == 'V' && std::isdigit(static_cast<unsigned char>(c[6])) &&
             std::isdigit(static_cast<unsigned char>(c[7]));
      const std::size_t h = v01_ ? 8 : 5;
      n_ = static_cast<int>(static_cast<std::uint8_t>(buf_[h + 4]));
      type_ = static_cast<int>(static_cast<std::uint8_t>(buf_[h + 5]));
      std::uint16_t rec = 0;
      std::memcpy(&rec, buf_.data() + h + 6, 2);
      header_size_ = v01_ ? 16 : 13;
      const int es = element_size(type_);
      if (es == 0) {
        fail("byte " + std::to_string(h + 5) + ": element type " + std::to_string(type_) +
             (type_ == 10 ? " (fixed point) is not supported" : " is unknown"));
        return;
      }
      if (n_ == 0) {
        fail("byte " + std::to_string(h + 4) + ": header says 0 signals per record");
        return;
      }
      if (rec != n_ * es) {
        sink_.on_error("header record size " + std::to_string(rec) + " differs from " + std::to_string(n_) +
                           " x " + std::to_string(es) + " bytes; using the latter",
                       true);
      }
      stride_ = static_cast<std::size_t>(n_ * es) + (v01_ ? 0 : 8);
      setup_channels();
      if (failed_) return;
      if (v01_) {
        sink_.on_error(opt_.assumed_period_s > 0
                           ? "PSP V01 files have no timestamps: using the given sample period"
                           : "PSP V01 files have no timestamps: samples numbered at an assumed 100 Hz",
                       true);
      }
      header_done_ = true;
      off_ = header_size_;
      consumed_ = header_size_;
    }
    const int es = element_size(type_);
    std::vector<double> vals(static_cast<std::size_t>(n_));
    while (buf_.size() - off_ >= stride_) {
      const std::byte* r = buf_.data() + off_;
      for (int k = 0; k < n_; ++k) vals[k] = element(r + k * es, type_);
      std::int64_t t_us = 0;
      if (v01_) {
        const double period = opt_.assumed_period_s > 0 ? opt_.assumed_period_s : 0.01;
        t_us = std::llround(static_cast<double>(records_) * period * 1e6);
      } else {
        std::uint64_t ts = 0;
        std::memcpy(&ts, r + n_ * es, 8);
        t_us = static_cast<std::int64_t>(ts);
      }
      emit(vals, t_us);
      ++records_;
      off_ += stride_;
      consumed_ += stride_;
    }
    // Keep only the unconsumed tail.
    if (off_ > (1u << 20)) {
      buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(off_));
      off_ = 0;
    }
  }

  void setup_channels() {
    roles_ = opt_.channels;
    if (roles_.empty()) {
      if (opt_.sensor == SensorKind::kMag) {
        roles_ = {ChannelRole::kMagX, ChannelRole::kMagY, ChannelRole::kMagZ};
      } else if (opt_.sensor == SensorKind::kGyro) {
        roles_ = {ChannelRole::kGyroX, ChannelRole::kGyroY, ChannelRole::kGyroZ};
      } else {
        roles_ = {ChannelRole::kAccelX, ChannelRole::kAccelY, ChannelRole::kAccelZ};
        if (n_ >= 6) {
          roles_.insert(roles_.end(), {ChannelRole::kFeatureX, ChannelRole::kFeatureY, ChannelRole::kFeatureZ});
        }
      }
    }
    if (static_cast<int>(roles_.size()) > n_) {
      fail("channel map names " + std::to_string(roles_.size()) + " channels, the file has " + std::to_string(n_));
    }
    roles_.resize(static_cast<std::size_t>(n_), ChannelRole::kIgnore);
  }

  void emit(const std::vector<double>& v, std::int64_t t_us) {
    Vec3 g[5] = {Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero(), Vec3::Zero()};
    bool present[5] = {false, false, false, false, false};
    for (int k = 0; k < n_; ++k) {
      const ChannelRole r = roles_[k];
      if (r == ChannelRole::kIgnore) continue;
      if (r == ChannelRole::kTime_s) {
        t_us = std::llround(v[k] * 1e6);
        continue;
      }
      const int idx = static_cast<int>(r) - static_cast<int>(ChannelRole::kAccelX);
      g[idx / 3](idx % 3) = v[k];
      present[idx / 3] = true;
    }
    for (int s = 0; s < 3; ++s) {
      if (!present[s]) continue;
      if (!g[s].allFinite()) {
        sink_.on_error("record " + std::to_string(records_) + ": non-finite value; reading dropped", true);
        continue;
      }
      Sample smp;
      smp.t_us = t_us;
      smp.id = SensorId{static_cast<SensorKind>(s), 0};
      smp.value = g[s];
      sink_.on_sample(smp);
    }
    if (present[3] && g[3].allFinite() && !g[3].isZero()) {
      sink_.on_feature(GivenFeature{SensorId{SensorKind::kAccel, 0}, g[3], t_us,
                                    static_cast<std::int64_t>(records_)});
    }
  }

  SampleSink& sink_;
  ReaderOptions opt_;
  std::vector<std::byte> buf_;
  std::size_t off_ = 0, consumed_ = 0, stride_ = 0, header_size_ = 0;
  bool header_done_ = false, failed_ = false, v01_ = false;
  int n_ = 0, type_ = 0;
  std::uint64_t records_ = 0;
  std::vector<ChannelRole> roles_;
};

bool probe(std::span<const std::byte> head) {
  return head.size() >= 5 && std::memcmp(head.data(), "MWLOG", 5) == 0;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) {
  return std::make_unique<PspReader>(sink, o);
}

}  // namespace

void register_psp(Registry& registry) {
  registry.add_reader(ReaderInfo{"psp", "MATLAB PSP binary_logger (MWLOGV01 and MWLOG)", &probe, &create});
}

}  // namespace imucal
