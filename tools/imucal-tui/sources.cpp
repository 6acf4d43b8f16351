#include "sources.hpp"

#include <poll.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <fstream>
#include <iterator>
#include <map>

#include "imucal/usb_boards.hpp"

namespace imucal::tui {

std::int64_t wall_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch()).count();
}

namespace {

// Replays at `speed` × the log's own pace (0: as fast as possible, a batch per step).
class Pacer {
 public:
  explicit Pacer(double speed) : speed_(speed) {}
  /// Whether the item at log time `t_us` is due now; `fed` items went out in this step.
  bool due(std::int64_t t_us, std::size_t fed) {
    const std::int64_t wall = wall_us();
    if (wall0_ < 0) wall0_ = wall;
    if (t0_ < 0) t0_ = t_us;
    if (speed_ <= 0) return fed <= 400;
    return static_cast<double>(t_us - t0_) <= static_cast<double>(wall - wall0_) * speed_;
  }
  /// Sleeps a little when nothing was due, so a paced replay does not spin.
  void idle(std::size_t fed, int wait_ms) const {
    if (speed_ > 0 && fed == 0) ::usleep(static_cast<useconds_t>(std::min(wait_ms, 20) * 1000));
  }

 private:
  double speed_;
  std::int64_t t0_ = -1, wall0_ = -1;
};

class LiveSource final : public Source {
 public:
  LiveSource(LinkSpec spec, std::unique_ptr<Link> link, std::string serial)
      : spec_(std::move(spec)), link_(std::move(link)), serial_(std::move(serial)) {}

  bool step(Session& s, int wait_ms) override {
    const std::int64_t now = wall_us();
    if (!link_) {
      reopen(s, now);
      if (!link_) {
        (void)s.poll(now);  // timers and status run on; nothing is sent
        ::usleep(static_cast<useconds_t>(std::min(wait_ms, 50) * 1000));
        return true;
      }
    }
    pollfd p{link_->fd(), POLLIN, 0};
    ::poll(&p, 1, wait_ms);
    std::uint8_t buf[4096];
    for (int rounds = 0; rounds < 64; ++rounds) {
      auto n = link_->read(buf);
      if (!n) {
        lost(s, n.error().message);
        return true;
      }
      if (*n == 0) break;
      s.feed(std::span<const std::uint8_t>(buf, *n), wall_us());
    }
    if ((p.revents & (POLLHUP | POLLERR)) && !(p.revents & POLLIN) && spec_.kind == LinkSpec::Kind::kSerial) {
      lost(s, "the port hung up (unplugged or rebooting?)");
      return true;
    }
    const auto out = s.poll(wall_us());
    if (!out.empty()) {
      if (auto w = link_->write(out); !w) lost(s, w.error().message);
    }
    return true;
  }
  std::int64_t now_us() const override { return wall_us(); }
  std::string describe() const override { return spec_.describe(); }
  bool live() const override { return true; }

 private:
  void lost(Session& s, const std::string& why) {
    link_.reset();
    s.link_lost(why, wall_us());
    next_try_us_ = wall_us() + 500000;
  }
  void reopen(Session& s, std::int64_t now) {
    if (now < next_try_us_) return;
    next_try_us_ = now + 500000;
    LinkSpec spec = spec_;
    if (spec.kind == LinkSpec::Kind::kSerial && ::access(spec.path.c_str(), F_OK) != 0 && !serial_.empty()) {
      // The board came back under another name: find it by its USB serial number.
      for (const UsbBoard& b : find_boards())
        if (b.serial == serial_ && !b.bootloader && !b.tty.empty()) spec.path = b.tty;
    }
    auto l = open_link(spec);
    if (!l) return;
    link_ = std::move(*l);
    if (spec.path != spec_.path) spec_.path = spec.path;
    s.link_restored(spec_.describe(), now);
  }

  LinkSpec spec_;
  std::unique_ptr<Link> link_;
  std::string serial_;
  std::int64_t next_try_us_ = 0;
};

// tlog: 8-byte big-endian µs timestamp, then one frame.
class TlogReplay final : public Source {
 public:
  TlogReplay(std::string path, std::vector<std::uint8_t> bytes, double speed)
      : path_(std::move(path)), b_(std::move(bytes)), pace_(speed) {}
  bool step(Session& s, int wait_ms) override {
    std::size_t fed = 0;
    while (pos_ + 9 <= b_.size()) {
      std::uint64_t ts = 0;
      for (int k = 0; k < 8; ++k) ts = (ts << 8) | b_[pos_ + static_cast<std::size_t>(k)];
      const std::int64_t t = static_cast<std::int64_t>(ts);
      if (!pace_.due(t, fed)) break;
      const std::uint8_t stx = b_[pos_ + 8];
      std::size_t total = 1;
      if ((stx == 0xFD || stx == 0xFE) && pos_ + 10 <= b_.size()) {
        const std::size_t len = b_[pos_ + 9];
        total = stx == 0xFD ? 12 + len + ((b_[pos_ + 10] & 1) ? 13 : 0) : 8 + len;
      }
      const std::size_t n = std::min(total, b_.size() - pos_ - 8);
      now_ = t;
      s.feed(std::span<const std::uint8_t>(b_.data() + pos_ + 8, n), t);
      (void)s.poll(t);
      pos_ += 8 + n;
      ++fed;
    }
    pace_.idle(fed, wait_ms);
    (void)s.poll(now_);
    return pos_ + 9 <= b_.size();
  }
  std::int64_t now_us() const override { return now_; }
  std::string describe() const override { return path_ + " (replay)"; }
  bool live() const override { return false; }

 private:
  std::string path_;
  std::vector<std::uint8_t> b_;
  Pacer pace_;
  std::size_t pos_ = 0;
  std::int64_t now_ = 0;
};

// Other formats: decoded once, then one stream per sensor kind handed over in time order.
class SampleReplay final : public Source {
 public:
  SampleReplay(std::string path, SampleBuffer buf, double speed) : path_(std::move(path)), pace_(speed) {
    // Per kind: a raw stream if there is one, else instance 0.
    std::map<int, StreamInfo> pick;
    for (const StreamInfo& si : buf.streams()) {
      const int k = static_cast<int>(si.id.kind);
      auto it = pick.find(k);
      if (it == pick.end() || (it->second.calibrated && !si.calibrated)) pick[k] = si;
    }
    for (auto& [k, si] : pick) streams_.push_back(si);
    for (const Sample& x : buf.samples()) {
      const int k = static_cast<int>(x.id.kind);
      const auto it = pick.find(k);
      if (!pick.empty() && (it == pick.end() || !(it->second.id == x.id))) continue;
      if (pick.empty() && x.id.instance != 0) continue;
      Sample y = x;
      y.id.instance = 0;
      samples_.push_back(y);
    }
    std::stable_sort(samples_.begin(), samples_.end(), [](const Sample& a, const Sample& b) { return a.t_us < b.t_us; });
    params_ = buf.params();
    info_ = buf.info();
    fixes_ = buf.fixes();
  }
  bool step(Session& s, int wait_ms) override {
    if (!started_) {
      started_ = true;
      SampleSink& in = s.samples();
      for (const auto& [k, v] : info_) in.on_info(k, v);
      for (const auto& [k, v] : params_) in.on_param(k, v);
      for (StreamInfo si : streams_) {
        si.id.instance = 0;
        in.on_stream(si);
      }
      for (const GeoFix& f : fixes_) in.on_fix(f);
    }
    std::size_t fed = 0;
    while (pos_ < samples_.size()) {
      const Sample& x = samples_[pos_];
      if (!pace_.due(x.t_us, fed)) break;
      now_ = x.t_us;
      s.samples().on_sample(x);
      (void)s.poll(now_);
      ++pos_, ++fed;
    }
    pace_.idle(fed, wait_ms);
    return pos_ < samples_.size();
  }
  std::int64_t now_us() const override { return now_; }
  std::string describe() const override { return path_ + " (replay)"; }
  bool live() const override { return false; }

 private:
  std::string path_;
  Pacer pace_;
  bool started_ = false;
  std::vector<StreamInfo> streams_;
  std::vector<Sample> samples_;
  std::map<std::string, double> params_;
  std::map<std::string, std::string> info_;
  std::vector<GeoFix> fixes_;
  std::size_t pos_ = 0;
  std::int64_t now_ = 0;
};

}  // namespace

Expected<std::unique_ptr<Source>> open_live(const LinkSpec& spec, std::string usb_serial, std::vector<std::string>* warnings) {
  auto l = open_link(spec);
  if (!l) return l.error();
  if (warnings) *warnings = (*l)->warnings;
  return std::unique_ptr<Source>(std::make_unique<LiveSource>(spec, std::move(*l), std::move(usb_serial)));
}

Expected<std::unique_ptr<Source>> open_replay(const Registry& registry, const std::string& path, double speed) {
  if (auto fd = open_regular(path); !fd) return fd.error();
  else ::close(*fd);
  std::ifstream f(path, std::ios::binary);
  if (!f) return make_error(ErrorCode::kIo, path + ": cannot open");
  std::vector<std::uint8_t> head(64);
  f.read(reinterpret_cast<char*>(head.data()), static_cast<std::streamsize>(head.size()));
  head.resize(static_cast<std::size_t>(f.gcount()));
  auto r = registry.detect(std::as_bytes(std::span<const std::uint8_t>(head)));
  if (!r) return make_error(r.error().code, path + ": " + r.error().message);
  if (std::string((*r)->name) == "tlog") {
    f.clear();
    f.seekg(0);
    std::vector<std::uint8_t> all((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
    return std::unique_ptr<Source>(std::make_unique<TlogReplay>(path, std::move(all), speed));
  }
  SampleBuffer buf;
  auto fmt = read_file(registry, path, buf, ReaderOptions{}, {});
  if (!fmt) return fmt.error();
  if (!buf.fatal().empty() && buf.samples().empty()) return make_error(ErrorCode::kFormat, path + ": " + buf.fatal());
  if (buf.samples().empty()) return make_error(ErrorCode::kInsufficientData, path + ": no samples to replay");
  return std::unique_ptr<Source>(std::make_unique<SampleReplay>(path, std::move(buf), speed));
}

}  // namespace imucal::tui
