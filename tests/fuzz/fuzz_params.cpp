// libFuzzer target: parameter files as users pass them to --decal-params (QGC .params,
// ArduPilot .param, name=value text), then the firmware calibrations built from them and undone.
// Any crash, hang or sanitizer report is a finding; a refused file is an answer.
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "imucal/imucal.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  auto params = imucal::parse_param_text(text, "fuzz");
  if (!params) return 0;
  for (const auto kind : {imucal::SensorKind::kAccel, imucal::SensorKind::kMag})
    for (int instance = 0; instance < 4; ++instance)
      if (auto cal = imucal::firmware_calibration(*params, imucal::SensorId{kind, instance}))
        (void)cal->to_raw(imucal::Vec3(0.1, -9.8, 0.3));
  return 0;
}
