// libFuzzer target: one reader (IMUCAL_FUZZ_READER) over arbitrary bytes, fed in two chunks
// split at a byte the input chooses, so chunk boundaries are fuzzed too; the parameters the file
// carries then build the firmware calibrations the batch tool would undo. Any crash, hang,
// sanitizer report or unbounded allocation is a finding.
#include <cstddef>
#include <cstdint>
#include <span>

#include "fuzz_support.hpp"
#include "imucal/imucal.hpp"

namespace {

// Counts instead of storing, so that memory stays flat whatever the input.
class CountingSink final : public imucal::SampleSink {
 public:
  void on_sample(const imucal::Sample& s) override { n += s.value.allFinite() ? 1 : 2; }
  void on_param(std::string_view name, double value) override {
    if (params.size() < 4096) params[std::string(name)] = value;
  }
  std::size_t n = 0;
  imucal::ParamSet params;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  static const imucal::Registry reg = imucal::Registry::with_builtins();
  static const imucal::ReaderInfo* info = *reg.reader(IMUCAL_FUZZ_READER);
  CountingSink sink;
  imucal::ReaderOptions o;
  o.threads = 1;
  auto r = info->create(sink, o);
  const std::size_t cut = size > 0 ? data[0] % (size + 1) : 0;
  const auto* b = reinterpret_cast<const std::byte*>(data);
  r->feed(std::span<const std::byte>(b, cut));
  r->feed(std::span<const std::byte>(b + cut, size - cut));
  r->finish();
  sink.n += imucal::fuzz::undo_firmware_calibrations(sink.params);
  return 0;
}
