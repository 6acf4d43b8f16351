/* imucal C API: opaque handles, no C++ types across it.
 *
 * Ownership: every object returned through an `imucal_*_new`/out-pointer belongs to the caller
 * and is released with its `imucal_*_free`; strings returned as `char*` are released with
 * imucal_string_free(). Borrowed pointers (`const char*` from an accessor) live as long as the
 * object they came from. Functions return 0 on success and a non-zero imucal_status otherwise,
 * with a message in *error (caller frees) when error is not NULL. A NULL handle or output pointer
 * is refused, never dereferenced: IMUCAL_INVALID_ARGUMENT from int functions, NULL (and *n = 0)
 * from pointer functions, nothing from void ones. Units: m/s², gauss, degrees,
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
/** Calibrates a recorded file the way imucal-batch does (every stage of imucal/pipeline.hpp):
 * `options_json` (NULL or "" for the defaults) names options as pipeline_options_from_json()
 * takes them, e.g. {"sensors": ["mag"], "lat_deg": -35.3, "lon_deg": 149.1, "date": "2015-06-01"}.
 * On success `*result_json` is the result document of docs/json-schema.md (caller frees with
 * imucal_string_free); sensors that failed are in its "failures", as in imucal-batch --json. */
IMUCAL_EXPORT int imucal_calibrate_file(const char* path, const char* options_json, char** result_json, char** error);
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

/* ---- Live session (imucal/session.hpp): the caller feeds the bytes it receives from the
 * vehicle, calls poll() every few tens of milliseconds and sends the bytes it returns. No
 * threads are started. Times are microseconds of the caller's clock (Unix time is best: the
 * recording is a tlog stamped with it). */

/** A live calibration session. */
typedef struct imucal_session imucal_session;

typedef struct imucal_session_options {
  int target_sysid;         /**< vehicle to talk to; -1: the first autopilot heard */
  int talk;                 /**< 1: a live vehicle (heartbeats, stream and parameter requests); 0: replaying a log */
  double hold_s;            /**< seconds of stillness that make an accelerometer point (default 1.5) */
  double imu_rate_hz;       /**< IMU message rate to request (default 100) */
  int have_position;        /**< 1: use lat/lon/alt below for the WMM field and gravity; 0: the vehicle's GPS */
  double lat_deg, lon_deg, alt_m;
  const char* accel_model;  /**< NULL: "diag_k" */
  const char* mag_model;    /**< NULL: "ellipsoid" */
} imucal_session_options;

/** Fills `o` with the defaults (live, first autopilot, 2 s holds, 100 Hz, GPS position). */
IMUCAL_EXPORT void imucal_session_options_init(imucal_session_options* o);
IMUCAL_EXPORT int imucal_session_new(const imucal_session_options* o, imucal_session** out, char** error);
IMUCAL_EXPORT void imucal_session_free(imucal_session* s);
/** Bytes received from the vehicle at `now_us`. */
IMUCAL_EXPORT void imucal_session_feed(imucal_session* s, const unsigned char* bytes, size_t n, long long now_us);
/** Advances timers and fits; returns the bytes to send now (`*n` of them). The buffer is
 * borrowed: valid until the next call on this session. */
IMUCAL_EXPORT const unsigned char* imucal_session_poll(imucal_session* s, long long now_us, size_t* n);
/** Tells the session the host's link went away (1) or came back (0). */
IMUCAL_EXPORT void imucal_session_link(imucal_session* s, int lost, const char* why, long long now_us);

/** Phases: 0 connecting, 1 parameters, 2 accelerometer, 3 magnetometer, 4 finished. */
typedef struct imucal_snapshot {
  int phase;
  int link_up;
  int firmware;               /**< 0 unknown, 1 PX4, 2 ArduPilot */
  int mavlink_version;
  size_t params_received, params_total;
  size_t accel_points;
  unsigned poses_done_mask;   /**< bit i: the course's pose i held (up, down, left, right, forward, backward, 45_left, ...) */
  int still;
  double hold_progress;       /**< 0..1 of the current hold */
  double accel_raw[3], accel_cal[3];  /**< m/s^2: decalibrated reading and with the live fit */
  double mag_raw[3], mag_cal[3];      /**< gauss */
  double accel_rms_before, accel_rms_after;  /**< |a| - g, m/s^2 (0 without a fit) */
  double mag_rms_before, mag_rms_after;      /**< |m| - F, gauss */
  double tilt_error_deg, heading_error_deg;  /**< worst-case 1 sigma from the live fits */
  double mag_gaps_pct;        /**< MotionCal gaps */
  int mag_sections;           /**< of ArduPilot's 80 geodesic sections */
  size_t mag_samples;
  int accel_complete, mag_complete;
  int write_state;            /**< 0 idle, 1 writing, 2 verifying, 3 done, 4 failed */
  size_t write_total, write_written, write_verified;
} imucal_snapshot;
IMUCAL_EXPORT void imucal_session_snapshot(const imucal_session* s, imucal_snapshot* out);
/** The whole snapshot as JSON, with the texts (status, instruction, advice, events); caller frees. */
IMUCAL_EXPORT char* imucal_session_snapshot_json(const imucal_session* s);
/** Commands: 2 or 3 switches to that phase; accept moves on; discard drops the last point. */
IMUCAL_EXPORT void imucal_session_set_phase(imucal_session* s, int phase);
IMUCAL_EXPORT void imucal_session_accept(imucal_session* s);
IMUCAL_EXPORT void imucal_session_discard_last(imucal_session* s);
/** Fits everything collected; the result document (docs/json-schema.md); caller frees. */
IMUCAL_EXPORT char* imucal_session_finish_json(imucal_session* s);
/** The last finished result through an exporter ("px4", "ardupilot", "json"); caller frees `*text`. */
IMUCAL_EXPORT int imucal_session_export(imucal_session* s, const char* exporter, char** text, char** error);
/** Writes the last finished result to the vehicle (backup it first with imucal_session_backup).
 * Progress in the snapshot's write_* fields. */
IMUCAL_EXPORT int imucal_session_write(imucal_session* s, char** error);
/** The vehicle's current values of the parameters a write would change, as a .params text. */
IMUCAL_EXPORT int imucal_session_backup(imucal_session* s, char** text, char** error);
/** The recording so far (tlog bytes, `*n`); borrowed until the next call on this session. */
IMUCAL_EXPORT const unsigned char* imucal_session_recording(const imucal_session* s, size_t* n);

/** Name of a status ("insufficient_data", ...); static storage. */
IMUCAL_EXPORT const char* imucal_status_string(int status);
/** imucal's version; static storage. */
IMUCAL_EXPORT const char* imucal_version_string(void);
IMUCAL_EXPORT void imucal_string_free(char* s);

#ifdef __cplusplus
}
#endif

#endif /* IMUCAL_IMUCAL_H */
