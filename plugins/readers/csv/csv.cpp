#include "plugins/readers/csv/csv.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <span>
#include <cstring>
#include <thread>

#include "imucal/plugin/stream_checks.hpp"
#include "plugins/readers/csv/decimal.hpp"
#include "imucal/plugin/text_parse.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

constexpr int kNoColumn = -1;
// Column index of t, ax, ay, az, gx, gy, gz, mx, my, mz.
using ColumnMap = std::array<int, 10>;
constexpr const char* kNames[10] = {"t", "ax", "ay", "az", "gx", "gy", "gz", "mx", "my", "mz"};

bool parse_header(std::string_view line, ColumnMap* map, int* n_cols) {
  map->fill(kNoColumn);
  int col = 0;
  std::size_t pos = 0;
  bool any = false;
  while (pos <= line.size()) {
    std::size_t c = line.find(',', pos);
    if (c == std::string_view::npos) c = line.size();
    std::string f(plugin::trim(line.substr(pos, c - pos)));
    std::transform(f.begin(), f.end(), f.begin(), [](unsigned char ch) { return std::tolower(ch); });
    if (f.size() >= 2 && f.front() == '"' && f.back() == '"') f = f.substr(1, f.size() - 2);
    for (int k = 0; k < 10; ++k) {
      if (f == kNames[k] && (*map)[k] == kNoColumn) {
        (*map)[k] = col;
        any = any || k > 0;
      }
    }
    ++col;
    pos = c + 1;
  }
  *n_cols = col;
  return any;
}

struct ParsedRow {
  std::int64_t line = 0;
  double t = 0;
  bool has_t = false;
  std::uint8_t groups = 0;  // bit 0 accel, 1 gyro, 2 mag
  Vec3 v[3];
};

struct ChunkOut {
  std::int64_t lines = 0;  // lines in the chunk
  std::int64_t rows = 0;   // rows that gave at least one reading
  // Readings in row order; their line within the chunk. Without a t column, t_us holds the
  // row's ordinal in the chunk until emit() numbers it.
  std::vector<Sample> samples;
  std::vector<std::int32_t> sample_line;
  std::int64_t line_base = 0;
  std::vector<std::pair<std::int64_t, std::string>> problems;  // (line, message)
  void clear() {
    lines = rows = line_base = 0;
    samples.clear();
    sample_line.clear();
    problems.clear();
  }
};

class CsvReader final : public Reader {
 public:
  CsvReader(SampleSink& sink, const ReaderOptions& o) : sink_(sink), checks_(sink, "line"), opt_(o) {}

  void feed(std::span<const std::byte> bytes) override {
    if (failed_) return;
    std::string_view text = plugin::as_text(bytes);
    if (!pending_.empty()) {
      // Complete the line left over from the previous chunk.
      const auto nl = text.find('\n');
      if (nl == std::string_view::npos) {
        pending_.append(text);
        return;
      }
      pending_.append(text.substr(0, nl + 1));
      const std::string line = std::move(pending_);
      pending_.clear();
      process(line, false);
      text.remove_prefix(nl + 1);
    }
    const auto last_nl = text.rfind('\n');
    if (last_nl == std::string_view::npos) {
      pending_.assign(text);
      return;
    }
    process(text.substr(0, last_nl + 1), false);
    pending_.assign(text.substr(last_nl + 1));
  }

  void finish() override {
    if (!pending_.empty() && !failed_) {
      if (!header_done_) {
        process(pending_ + "\n", false);
      } else {
        sink_.on_error("line " + std::to_string(line_ + 1) +
                           ": the file does not end with a newline; if it was cut short, this "
                           "last row may be truncated",
                       true);
        process(pending_, true);
      }
      pending_.clear();
    }
    if (!header_done_ && !failed_) fail("no header line found");
    checks_.finish();
  }

 private:
  void fail(const std::string& why) {
    failed_ = true;
    sink_.on_error(why, false);
  }

  // Whole lines only (a final unterminated line when `last_unterminated`).
  void process(std::string_view text, bool last_unterminated) {
    if (!header_done_) {
      const auto nl = text.find('\n');
      const std::string_view line = plugin::trim(plugin::strip_bom(text.substr(0, nl)));
      ++line_;
      if (!parse_header(line, &map_, &n_cols_)) {
        fail("line 1: the header names none of ax,ay,az,gx,gy,gz,mx,my,mz (got \"" +
             std::string(line.substr(0, 80)) + "\")");
        return;
      }
      for (int g = 0; g < 3; ++g) {
        int have = 0;
        for (int a = 0; a < 3; ++a) have += map_[1 + 3 * g + a] != kNoColumn;
        if (have != 0 && have != 3) {
          fail(std::string("line 1: the header has only some of ") + kNames[1 + 3 * g] + "," +
               kNames[2 + 3 * g] + "," + kNames[3 + 3 * g]);
          return;
        }
      }
      if (map_[0] == kNoColumn) {
        sink_.on_error("no t column: samples are numbered at an assumed 100 Hz", true);
      }
      wanted_.assign(static_cast<std::size_t>(n_cols_), 0);
      if (map_[0] != kNoColumn) wanted_[map_[0]] = 1;
      for (int g = 0; g < 3; ++g)
        if (map_[1 + 3 * g] != kNoColumn && (opt_.sensors & (1u << g)))
          for (int a = 0; a < 3; ++a) wanted_[map_[1 + 3 * g + a]] = 1;
      header_done_ = true;
      if (nl == std::string_view::npos) return;
      text.remove_prefix(nl + 1);
    }
    if (text.empty()) return;
    if (!hinted_ && text.size() > (1u << 20)) {
      // Rows ≈ bytes (of the whole input when known) / length of the first data line: one
      // allocation per stream instead of a vector doubling through the file.
      const auto nl = text.find('\n');
      const std::uint64_t bytes = std::max<std::uint64_t>(text.size(), opt_.input_bytes);
      if (nl != std::string_view::npos && nl > 0) sink_.on_size_hint(static_cast<std::size_t>(bytes / (nl + 1) + 16));
      hinted_ = true;
    }
    // Split on newline boundaries for parallel parsing of big chunks.
    unsigned nt = opt_.threads == 0 ? std::max(1u, std::thread::hardware_concurrency()) : opt_.threads;
    if (text.size() < (4u << 20)) nt = 1;
    std::vector<std::string_view> parts;
    std::size_t start = 0;
    for (unsigned k = 1; k < nt; ++k) {
      std::size_t cut = text.size() * k / nt;
      cut = text.find('\n', std::max(cut, start));
      if (cut == std::string_view::npos) break;
      parts.push_back(text.substr(start, cut + 1 - start));
      start = cut + 1;
    }
    parts.push_back(text.substr(start));
    if (outs_.size() < parts.size()) outs_.resize(parts.size());
    for (std::size_t k = 0; k < parts.size(); ++k) outs_[k].clear();
    const std::span<ChunkOut> outs(outs_.data(), parts.size());
    // Each worker numbers its lines from 1 and counts them; the offsets are fixed up after.
    auto work = [&](std::size_t k) { parse_chunk(parts[k], 1, last_unterminated && k + 1 == parts.size(), &outs[k]); };
    if (parts.size() == 1) {
      work(0);
    } else {
      std::vector<std::thread> pool;
      for (std::size_t k = 0; k < parts.size(); ++k) pool.emplace_back(work, k);
      for (auto& t : pool) t.join();
    }
    std::int64_t ln = line_;
    for (ChunkOut& o : outs) {
      o.line_base = ln;
      for (auto& pr : o.problems) pr.first += ln;
      std::sort(o.problems.begin(), o.problems.end(),
                [](const auto& a, const auto& b) { return a.first < b.first; });
      ln += o.lines;
    }
    line_ = ln;
    for (ChunkOut& o : outs) emit(o);
  }

  // The common case: every field a plain finite number. Anything else (empty fields, text,
  // NaN, a wrong count) returns nullptr and takes the careful path that explains it. Reads
  // from `p` to the row's newline (or `end`) in one pass: no separate search for the newline.
  // Returns where the next row starts.
  const char* fast_row(const char* p, const char* end, std::int64_t line, ChunkOut* out) const {
    double v[64];
    int nf = 0;
    while (true) {
      if (nf >= 64 || nf >= n_cols_) return nullptr;
      if (!wanted_[nf]) {
        // A column nobody asked for: skip to its end without decoding it.
        p = skip_field(p, end);
        ++nf;
        if (p == end) break;
        if (*p == '\n') {
          ++p;
          break;
        }
        ++p;
        continue;
      }
      while (p < end && *p == ' ') ++p;
      if (p < end && *p == '+') ++p;
      const auto [q, ec] = csv::parse_decimal(p, end, &v[nf]);
      if (ec != std::errc() || q == p || !std::isfinite(v[nf])) return nullptr;
      p = q;
      while (p < end && *p == ' ') ++p;
      ++nf;
      if (p == end) break;
      if (*p == ',') {
        ++p;
        continue;
      }
      // The row's end: a newline, or a carriage return right before it (CRLF rows).
      if (*p == '\r' && p + 1 < end && p[1] == '\n') ++p;
      else if (*p == '\r' && p + 1 == end) {
        ++p;
        break;
      }
      if (*p != '\n') return nullptr;
      ++p;
      break;
    }
    if (nf != n_cols_) return nullptr;
    ParsedRow r;
    r.line = line;
    if (map_[0] != kNoColumn) {
      r.t = v[map_[0]];
      r.has_t = true;
    }
    for (int g = 0; g < 3; ++g) {
      if (map_[1 + 3 * g] == kNoColumn || !(opt_.sensors & (1u << g))) continue;
      r.v[g] = Vec3(v[map_[1 + 3 * g]], v[map_[2 + 3 * g]], v[map_[3 + 3 * g]]);
      r.groups |= static_cast<std::uint8_t>(1u << g);
    }
    push_row(r, out);
    return p;
  }

  // The first ',' or '\n' at or after p (or end). Fields are ~10 bytes: eight at a time
  // (the classic has-zero-byte test on x ^ ',' and x ^ '\n') beats a byte loop or memchr.
  static const char* skip_field(const char* p, const char* end) {
    constexpr std::uint64_t kOnes = 0x0101010101010101ull, kHigh = 0x8080808080808080ull;
    while (std::endian::native == std::endian::little && end - p >= 8) {
      std::uint64_t x;
      std::memcpy(&x, p, 8);
      const std::uint64_t c = x ^ (kOnes * ','), n = x ^ (kOnes * '\n');
      const std::uint64_t hit = ((c - kOnes) & ~c & kHigh) | ((n - kOnes) & ~n & kHigh);
      if (hit != 0) return p + (std::countr_zero(hit) >> 3);  // the lowest hit is exact (little-endian)
      p += 8;
    }
    while (p < end && *p != ',' && *p != '\n') ++p;
    return p;
  }

  // Converts a parsed row into samples (worker side).
  void push_row(const ParsedRow& r, ChunkOut* out) const {
    std::int64_t t_us = out->rows;
    if (r.has_t) {
      long long us = 0;
      if (!plugin::seconds_to_us(r.t, &us)) {
        out->problems.emplace_back(r.line, "time out of range; row dropped");
        return;
      }
      t_us = us;
    }
    ++out->rows;
    for (int g = 0; g < 3; ++g) {
      if (!(r.groups & (1u << g))) continue;
      Sample smp;
      smp.t_us = t_us;
      smp.id = SensorId{static_cast<SensorKind>(g), 0};
      smp.value = g == 2 ? Vec3(r.v[g] * opt_.mag_to_gauss) : r.v[g];
      out->samples.push_back(smp);
      out->sample_line.push_back(static_cast<std::int32_t>(r.line));
    }
  }

  void parse_chunk(std::string_view text, std::int64_t line, bool last_unterminated, ChunkOut* out) const {
    out->samples.reserve(text.size() / 30 + 1);
    out->sample_line.reserve(text.size() / 30 + 1);
    std::array<std::string_view, 64> fields{};
    std::size_t pos = 0;
    const char* const text_end = text.data() + text.size();
    while (pos < text.size()) {
      if (const char* next = fast_row(text.data() + pos, text_end, line, out)) {
        pos = static_cast<std::size_t>(next - text.data());
        ++line;
        ++out->lines;
        continue;
      }
      std::size_t nl = text.find('\n', pos);
      const bool unterminated = nl == std::string_view::npos;
      if (unterminated) nl = text.size();
      std::string_view row = text.substr(pos, nl - pos);
      pos = nl + 1;
      const std::int64_t this_line = line++;
      ++out->lines;
      if (!row.empty() && row.back() == '\r') row.remove_suffix(1);
      if (plugin::trim(row).empty()) continue;
      int nf = 0;
      std::size_t fp = 0;
      while (nf < 64) {
        const std::size_t c = row.find(',', fp);
        fields[nf++] = row.substr(fp, c == std::string_view::npos ? std::string_view::npos : c - fp);
        if (c == std::string_view::npos) break;
        fp = c + 1;
      }
      if (nf != n_cols_) {
        out->problems.emplace_back(this_line, (unterminated && last_unterminated ? "truncated last line: " : "") +
                                                  std::string("expected ") + std::to_string(n_cols_) +
                                                  " fields, got " + std::to_string(nf) + "; row dropped");
        continue;
      }
      ParsedRow r;
      r.line = this_line;
      if (map_[0] != kNoColumn) {
        if (!plugin::parse_number(fields[map_[0]], &r.t) || !std::isfinite(r.t)) {
          out->problems.emplace_back(this_line, "time field \"" + std::string(fields[map_[0]].substr(0, 24)) +
                                                    "\" is not a finite number; row dropped");
          continue;
        }
        r.has_t = true;
      }
      for (int g = 0; g < 3; ++g) {
        const int c0 = map_[1 + 3 * g];
        if (c0 == kNoColumn || !(opt_.sensors & (1u << g))) continue;
        int empty = 0;
        bool ok = true;
        std::string bad;
        for (int a = 0; a < 3; ++a) {
          const std::string_view f = fields[map_[1 + 3 * g + a]];
          if (plugin::trim(f).empty()) {
            ++empty;
            continue;
          }
          double v = 0;
          if (!plugin::parse_number(f, &v) || !std::isfinite(v)) {
            ok = false;
            bad = std::string(kNames[1 + 3 * g + a]) + " = \"" + std::string(plugin::trim(f).substr(0, 24)) + "\"";
          }
          r.v[g](a) = v;
        }
        if (empty == 3) continue;  // not sampled in this row
        if (empty != 0) {
          ok = false;
          bad = std::string(kNames[1 + 3 * g]) + ".." + kNames[3 + 3 * g] + " partly empty";
        }
        if (!ok) {
          out->problems.emplace_back(this_line, bad + " is not a finite number; reading dropped");
          continue;
        }
        r.groups |= static_cast<std::uint8_t>(1u << g);
      }
      if (r.groups != 0) push_row(r, out);
    }
  }

  // Sequential: time order per sensor across chunks (StreamChecks), then the samples go out in one batch.
  void emit(ChunkOut& o) {
    auto pit = o.problems.begin();
    std::size_t keep = 0;
    const bool numbered = map_[0] == kNoColumn;
    for (std::size_t i = 0; i < o.samples.size(); ++i) {
      Sample s = o.samples[i];
      const std::int64_t line = o.line_base + o.sample_line[i];
      while (pit != o.problems.end() && pit->first < line) {
        report(pit->first, pit->second);
        ++pit;
      }
      if (numbered) s.t_us = (index_ + s.t_us) * 10000;  // assumed 100 Hz
      checks_.at(static_cast<std::uint64_t>(line));
      if (!checks_.admit(s)) continue;
      o.samples[keep++] = s;
    }
    index_ += o.rows;
    sink_.on_samples(std::span<const Sample>(o.samples.data(), keep));
    for (; pit != o.problems.end(); ++pit) report(pit->first, pit->second);
  }

  void report(std::int64_t line, const std::string& msg) {
    sink_.on_error("line " + std::to_string(line) + ": " + msg, true);
  }

  SampleSink& sink_;
  plugin::StreamChecks checks_;  // time order per stream, as every reader checks it
  ReaderOptions opt_;
  std::string pending_;
  bool header_done_ = false;
  bool hinted_ = false;
  bool failed_ = false;
  ColumnMap map_{};
  std::vector<char> wanted_;  // by column: decoded (char, not the bit-packed vector<bool>: read per field)
  std::vector<ChunkOut> outs_;  // kept between chunks: their buffers are reused, not faulted in anew
  int n_cols_ = 0;
  std::int64_t line_ = 0;
  std::int64_t index_ = 0;
};

bool probe(std::span<const std::byte> head) {
  const std::string_view line = plugin::first_line(plugin::as_text(head));
  if (line.find(',') == std::string_view::npos) return false;
  ColumnMap m;
  int n = 0;
  return parse_header(line, &m, &n);
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) {
  return std::make_unique<CsvReader>(sink, o);
}

}  // namespace

void register_csv(Registry& registry) {
  registry.add_reader(ReaderInfo{"csv", "CSV with a header naming t,ax..az,gx..gz,mx..mz", &probe, &create});
}

}  // namespace imucal
