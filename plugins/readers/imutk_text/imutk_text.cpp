#include "plugins/readers/imutk_text/imutk_text.hpp"

#include <string>

#include "imucal/plugin/stream_checks.hpp"
#include "imucal/plugin/text_parse.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

class ImutkReader final : public Reader {
 public:
  ImutkReader(SampleSink& sink, const ReaderOptions& o)
      : sink_(sink), checks_(sink, "line"), kind_(o.sensor.value_or(SensorKind::kAccel)), scale_(kind_ == SensorKind::kMag ? o.mag_to_gauss : 1.0) {}

  void feed(std::span<const std::byte> bytes) override {
    std::string_view text = plugin::as_text(bytes);
    while (!text.empty()) {
      const auto nl = text.find('\n');
      if (nl == std::string_view::npos) {
        pending_.append(text);
        return;
      }
      if (pending_.empty()) {
        line(text.substr(0, nl), false);
      } else {
        pending_.append(text.substr(0, nl));
        line(pending_, false);
        pending_.clear();
      }
      text.remove_prefix(nl + 1);
    }
  }

  void finish() override {
    if (!pending_.empty()) line(pending_, true);
    pending_.clear();
    if (count_ == 0) sink_.on_error("no valid lines of the form 't x y z'", false);
    checks_.finish();
  }

 private:
  void line(std::string_view l, bool unterminated) {
    ++line_;
    l = plugin::trim(line_ == 1 ? plugin::strip_bom(l) : l);
    if (l.empty() || l.front() == '#' || l.front() == '%') return;
    const auto f = plugin::split_ws(l);
    auto warn = [&](const std::string& m) {
      sink_.on_error("line " + std::to_string(line_) + ": " + (unterminated ? "truncated last line: " : "") + m, true);
    };
    if (f.size() != 4) return warn("expected 4 numbers (t x y z), got " + std::to_string(f.size()) + "; dropped");
    double v[4];
    for (int k = 0; k < 4; ++k) {
      if (!plugin::parse_number(f[k], &v[k]) || !std::isfinite(v[k]))
        return warn("\"" + std::string(f[k].substr(0, 24)) + "\" is not a finite number; dropped");
    }
    long long t_us = 0;
    if (!plugin::seconds_to_us(v[0], &t_us)) return warn("time out of range; dropped");
    const Sample s{t_us, SensorId{kind_, 0}, Vec3(v[1], v[2], v[3]) * scale_};
    checks_.at(static_cast<std::uint64_t>(line_));
    if (!checks_.admit(s)) return;  // time repeats or goes backwards: reported there
    if (unterminated) warn("the file does not end with a newline; kept, but it may be cut short");
    ++count_;
    sink_.on_sample(s);
  }

  SampleSink& sink_;
  plugin::StreamChecks checks_;  // time order, as every reader checks it
  SensorKind kind_;
  double scale_;
  std::string pending_;
  std::int64_t line_ = 0;
  std::size_t count_ = 0;
};

bool probe(std::span<const std::byte> head) {
  const std::string_view l = plugin::first_line(plugin::as_text(head));
  const auto f = plugin::split_ws(l);
  if (f.size() != 4) return false;
  double v = 0;
  for (const auto& x : f)
    if (!plugin::parse_number(x, &v)) return false;
  return true;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) {
  return std::make_unique<ImutkReader>(sink, o);
}

}  // namespace

void register_imutk_text(Registry& registry) {
  registry.add_reader(ReaderInfo{"imutk_text", "imu_tk text: t x y z per line, no header", &probe, &create});
}

}  // namespace imucal
