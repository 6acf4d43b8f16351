/* imucal C API: opaque handles, no C++ types across it.
 *
 * Ownership: every object returned through an `imucal_*_new`/out-pointer belongs to the caller
 * and is released with its `imucal_*_free`; strings returned as `char*` are released with
 * imucal_string_free(). Borrowed pointers (`const char*` from an accessor) live as long as the
 * object they came from. Functions return 0 on success and a non-zero imucal_status otherwise,
 * with a message in *error (caller frees) when error is not NULL. Units: m/s², gauss, degrees,
 * metres; frames: the sensor frame of the input. */
#ifndef IMUCAL_IMUCAL_H
#define IMUCAL_IMUCAL_H

#include <stddef.h>

#include "imucal/export.hpp"

#ifdef __cplusplus
extern "C" {
#endif

typedef enum imucal_status {
  IMUCAL_OK = 0,
  IMUCAL_INVALID_ARGUMENT = 1,
  IMUCAL_IO = 2,
  IMUCAL_FORMAT = 3,
  IMUCAL_NOT_FOUND = 4,
  IMUCAL_INSUFFICIENT_DATA = 5,
  IMUCAL_NO_CONVERGENCE = 6,
  IMUCAL_UNSUPPORTED = 7
} imucal_status;

/** A calibration result (one sensor). */
typedef struct imucal_result imucal_result;

/** Calibrates a magnetometer from `n` raw vectors (xyz interleaved, gauss). `field_gauss` <= 0
 * normalises to the mean norm (the course); `model` NULL = "ellipsoid". */
IMUCAL_EXPORT int imucal_calibrate_mag(const double* xyz, size_t n, double field_gauss, const char* model,
                                       imucal_result** out, char** error);
/** Calibrates an accelerometer from `n` still feature points (xyz interleaved, m/s²) with target
 * `gravity` (<= 0: 9.80665); `model` NULL = "diag_k". */
IMUCAL_EXPORT int imucal_calibrate_accel_points(const double* xyz, size_t n, double gravity, const char* model,
                                                imucal_result** out, char** error);
/** calibrated = M·(raw + b): M row-major (9 doubles), b (3 doubles). */
IMUCAL_EXPORT void imucal_result_affine(const imucal_result* r, double M[9], double b[3]);
/** Residual RMS of |calibrated| − target before and after, target units. */
IMUCAL_EXPORT void imucal_result_residuals(const imucal_result* r, double* rms_before, double* rms_after);
/** The result as the JSON object of one calibration (docs/json-schema.md); caller frees. */
IMUCAL_EXPORT char* imucal_result_json(const imucal_result* r);
IMUCAL_EXPORT void imucal_result_free(imucal_result* r);

/** The expected field and normal gravity (WMM2025 through GeographicLib). `year` 0 = today. */
typedef struct imucal_field {
  double F_nT, H_nT, X_nT, Y_nT, Z_nT, I_deg, D_deg, g_mps2;
} imucal_field;
IMUCAL_EXPORT int imucal_expected_field(double lat_deg, double lon_deg, double alt_m, double year, imucal_field* out,
                                        char** error);

/** Name of a status ("insufficient_data", ...); static storage. */
IMUCAL_EXPORT const char* imucal_status_string(int status);
/** imucal's version; static storage. */
IMUCAL_EXPORT const char* imucal_version_string(void);
IMUCAL_EXPORT void imucal_string_free(char* s);

#ifdef __cplusplus
}
#endif

#endif /* IMUCAL_IMUCAL_H */
