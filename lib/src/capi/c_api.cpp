// The C API (include/imucal/imucal.h) over the C++ library.
#include "imucal/result_json.hpp"
#include "imucal/imucal.h"

#include <cstdlib>
#include <cstring>
#include <span>
#include <string>

#include "capi/c_api_support.hpp"
#include "imucal/calibrate.hpp"
#include "imucal/pipeline.hpp"

struct imucal_result {
  imucal::InputResult doc;  // one calibration, in the document shape for JSON
};

namespace {

using imucal::detail::c_fail;
using imucal::detail::c_registry;
using imucal::detail::c_string;

// The fit judged by the pipeline's judge stage, as imucal-batch and Python judge it.
int deliver(imucal::Expected<imucal::SensorResult> r, imucal_result** out, char** error, std::span<const imucal::Vec3> raw_mag = {}) {
  if (!r) return c_fail(r.error(), error);
  auto* res = new imucal_result;
  res->doc = imucal::judged_result(c_registry(), std::move(*r), raw_mag, "(C API)", "c");
  *out = res;
  return 0;
}

}  // namespace

extern "C" {

int imucal_calibrate_mag(const double* xyz, size_t n, double field_gauss, const char* model, imucal_result** out,
                         char** error) {
  if (xyz == nullptr || out == nullptr) return c_fail({imucal::ErrorCode::kInvalidArgument, "null pointer"}, error);
  std::vector<imucal::Vec3> v(n);
  for (size_t i = 0; i < n; ++i) v[i] = imucal::Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  imucal::MagTaskOptions o;
  if (model != nullptr) o.model = model;
  if (field_gauss > 0) o.field_gauss = field_gauss;
  return deliver(imucal::calibrate_mag_vectors(c_registry(), v, o), out, error, v);
}

int imucal_calibrate_accel_points(const double* xyz, size_t n, double gravity, const char* model, imucal_result** out,
                                  char** error) {
  if (xyz == nullptr || out == nullptr) return c_fail({imucal::ErrorCode::kInvalidArgument, "null pointer"}, error);
  std::vector<imucal::FeaturePoint> pts(n);
  for (size_t i = 0; i < n; ++i) pts[i].mean = imucal::Vec3(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
  imucal::AccelTaskOptions o;
  if (model != nullptr) o.model = model;
  if (gravity > 0) o.gravity_mps2 = gravity;
  return deliver(imucal::calibrate_accel_points(c_registry(), pts, o), out, error);
}

int imucal_calibrate_file(const char* path, const char* options_json, char** result_json, char** error) {
  if (path == nullptr || result_json == nullptr) return c_fail({imucal::ErrorCode::kInvalidArgument, "null pointer"}, error);
  auto o = imucal::pipeline_options_from_json(options_json == nullptr ? "" : options_json);
  if (!o) return c_fail(o.error(), error);
  auto r = imucal::calibrate_input(c_registry(), path, *o);
  if (!r) return c_fail(r.error(), error);
  *result_json = c_string(imucal::to_json(*r));
  return 0;
}

void imucal_result_affine(const imucal_result* r, double M[9], double b[3]) {
  if (r == nullptr || M == nullptr || b == nullptr) return;
  const imucal::Affine& a = r->doc.calibrations[0].calibration.affine;
  for (int i = 0; i < 3; ++i) {
    b[i] = a.b(i);
    for (int j = 0; j < 3; ++j) M[3 * i + j] = a.M(i, j);
  }
}

void imucal_result_residuals(const imucal_result* r, double* rms_before, double* rms_after) {
  if (r == nullptr) return;
  if (rms_before != nullptr) *rms_before = r->doc.calibrations[0].before.rms;
  if (rms_after != nullptr) *rms_after = r->doc.calibrations[0].after.rms;
}

char* imucal_result_json(const imucal_result* r) {
  if (r == nullptr) return nullptr;
  return c_string(imucal::to_json(r->doc));
}

void imucal_result_free(imucal_result* r) { delete r; }

int imucal_expected_field(double lat_deg, double lon_deg, double alt_m, double year, imucal_field* out, char** error) {
  if (out == nullptr) return c_fail({imucal::ErrorCode::kInvalidArgument, "null pointer"}, error);
  auto f = imucal::expected_field(imucal::GeoPosition{lat_deg, lon_deg, alt_m, year, "c-api"});
  if (!f) return c_fail(f.error(), error);
  *out = imucal_field{f->F_nT, f->H_nT, f->X_nT, f->Y_nT, f->Z_nT, f->I_deg, f->D_deg, f->g_mps2};
  return 0;
}

const char* imucal_status_string(int status) {
  static const char* names[] = {"ok", "invalid_argument", "io", "format", "not_found", "insufficient_data", "no_convergence",
                                "unsupported"};
  return status >= 0 && status < 8 ? names[status] : "unknown";
}

const char* imucal_version_string(void) { return IMUCAL_VERSION_STRING; }

void imucal_string_free(char* s) { std::free(s); }

}  // extern "C"
