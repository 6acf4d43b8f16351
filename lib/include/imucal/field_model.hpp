#pragma once
/// @file field_model.hpp
/// The expected magnetic field (World Magnetic Model through GeographicLib) and local normal
/// gravity (WGS84) at a position and date.

#include <string>
#include <string_view>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/export.hpp"

namespace imucal {

/// Where and when.
struct GeoPosition {
  double lat_deg = 0;      ///< geodetic latitude, degrees north (−90..90)
  double lon_deg = 0;      ///< longitude, degrees east (−180..360)
  double alt_m = 0;        ///< height above the WGS84 ellipsoid, m
  double year = 0;         ///< fractional year (2025.5 = early July 2025); 0 = today
  std::string source;      ///< "user", "gps:<stream>" ...
  std::string date_source = {};  ///< where `year` came from: "user" (--date), "gps:<message>" (its UTC time); "" with year 0: today
  std::string date_reason = {};  ///< with year 0: why today ("the log has no vehicle time ..."); empty: no --date and no GPS time
};

/// The field and gravity a calibration should reproduce there.
struct ExpectedField {
  double F_nT = 0, H_nT = 0;  ///< total and horizontal intensity, nT
  double X_nT = 0, Y_nT = 0, Z_nT = 0;  ///< north, east, down components, nT
  double I_deg = 0;           ///< inclination, degrees down from horizontal
  double D_deg = 0;           ///< declination, degrees east of north
  double g_mps2 = 0;          ///< normal gravity (WGS84, with height), m/s²
  double year = 0;            ///< fractional year used
  std::string date;           ///< YYYY-MM-DD used
  std::string date_source;    ///< "user", "gps:<message>" (the log's GPS time) or "today"
  std::string date_reason;    ///< with "today": why the input gave no date (GeoPosition::date_reason); not in the JSON
  std::string model;          ///< the model file used: "wmm2015v2", "wmm2025", "wmmhr2025"
  std::vector<std::string> warnings;  ///< date outside the model's validity, ...
  double F_gauss() const { return F_nT * 1e-5; }
};

/// Parses YYYY-MM-DD (or YYYY-MM, or a fractional year such as 2026.5) into a fractional year.
IMUCAL_EXPORT Expected<double> parse_year(const std::string& text);

/// A date given by the user (--date) must lie where imucal has a magnetic model: the WMM
/// epochs cover 2010.0-2030.0 (wmm2010 .. wmm2025); the error names the range. (A log's own
/// GPS date outside it is extrapolated, with a warning.)
IMUCAL_EXPORT Expected<double> parse_model_date(const std::string& text);

/// YYYY-MM-DD of a fractional year.
IMUCAL_EXPORT std::string date_of_year(double year);

/// Which magnetic model: the WMM of the date's epoch, or the high-resolution WMMHR (the WMM
/// plus the crustal field to degree 133), which exists for 2025-2030 only.
enum class FieldModel { kWmm, kWmmHr };
/// "wmm" or "wmmhr".
IMUCAL_EXPORT Expected<FieldModel> field_model_from_string(std::string_view name);
IMUCAL_EXPORT const char* to_string(FieldModel model);

/// A model file and the years it is valid for.
struct ModelEpoch {
  std::string name;           ///< "wmm2015v2": the files NAME.wmm and NAME.wmm.cof
  double from_year = 0, to_year = 0;
};

/// The model a date calls for, installed or not: the WMM whose validity holds the date
/// (wmm2010 for 2010.0-2015.0, wmm2015v2, wmm2020, wmm2025 for 2025.0-2030.0; a date on a
/// boundary takes the newer model), the nearest one outside 2010-2030; kWmmHr: wmmhr2025
/// within 2025.0-2030.0, else the WMM of the date.
IMUCAL_EXPORT ModelEpoch model_for_year(double year, FieldModel model);

/// A model found on disk for a date, and why it is not the one the date calls for.
struct ModelChoice {
  ModelEpoch epoch;
  std::string dir;                    ///< the folder that holds it
  std::vector<std::string> warnings;  ///< not installed (and what was used instead), no WMMHR for the date
};

/// The folders searched for models, in order: $IMUCAL_MAGNETIC_PATH (':'-separated) alone
/// when set; else the installed share/imucal/magnetic beside the library, the build tree's
/// converted models (all epochs, when ../shared/data/wmm was there at build time) and the
/// project's data/magnetic (the bundled wmm2025).
IMUCAL_EXPORT std::vector<std::string> magnetic_model_dirs();

/// The folder of the bundled wmm2025 (the first of magnetic_model_dirs() that holds it).
IMUCAL_EXPORT std::string default_magnetic_dir();

/// The model for `year` (0: today) found in `dir` (default: magnetic_model_dirs()); when it is
/// not installed, the installed WMM nearest in time, with a warning saying so. Error only when
/// no model is installed at all.
IMUCAL_EXPORT Expected<ModelChoice> choose_field_model(double year, FieldModel model = FieldModel::kWmm,
                                                       const std::string& dir = {});

/// The field by the model of the date (choose_field_model) and gravity at `where`. Errors for
/// positions outside valid ranges or no model installed; warns (in the result) for dates
/// outside the model's validity and for a model replaced by another.
IMUCAL_EXPORT Expected<ExpectedField> expected_field(const GeoPosition& where, FieldModel model = FieldModel::kWmm,
                                                     const std::string& dir = {});

/// The same by the named model file (NAME.wmm in `dir`, default the first of
/// magnetic_model_dirs() that holds it), whatever the date.
IMUCAL_EXPORT Expected<ExpectedField> expected_field_of_model(const GeoPosition& where, const std::string& name,
                                                              const std::string& dir = {});

/// Converts NOAA's WMM.COF text (WMM, degree 12, or WMMHR, degree 133 with secular variation to
/// a lower degree) into GeographicLib's pair of files (its MagneticModel format,
/// https://geographiclib.sourceforge.io/C++/doc/magnetic.html):
/// `wmm` receives NAME.wmm (text), `cof` receives NAME.wmm.cof (binary).
IMUCAL_EXPORT Expected<void> convert_wmm_cof(const std::string& cof_text, const std::string& name,
                                             std::string* wmm, std::string* cof);

}  // namespace imucal
