#pragma once
/// @file field_model.hpp
/// The expected magnetic field (World Magnetic Model through GeographicLib) and local normal
/// gravity (WGS84) at a position and date.

#include <string>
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
  std::string model;          ///< "wmm2025"
  std::vector<std::string> warnings;  ///< date outside the model's validity, ...
  double F_gauss() const { return F_nT * 1e-5; }
};

/// Parses YYYY-MM-DD (or YYYY-MM, or a fractional year such as 2026.5) into a fractional year.
IMUCAL_EXPORT Expected<double> parse_year(const std::string& text);

/// The folder that holds the magnetic models: $IMUCAL_MAGNETIC_PATH, else the project's
/// data/magnetic (build tree), else the installed share/imucal/magnetic.
IMUCAL_EXPORT std::string default_magnetic_dir();

/// Evaluates the model `name` (default wmm2025) from `dir` (default default_magnetic_dir()).
/// Errors for positions outside valid ranges or a missing model file; warns (in the result) for
/// dates outside the model's validity.
IMUCAL_EXPORT Expected<ExpectedField> expected_field(const GeoPosition& where, const std::string& dir = {},
                                                     const std::string& name = "wmm2025");

/// Converts NOAA's WMM.COF text into GeographicLib's pair of files (its MagneticModel format,
/// https://geographiclib.sourceforge.io/C++/doc/magnetic.html):
/// `wmm` receives NAME.wmm (text), `cof` receives NAME.wmm.cof (binary).
IMUCAL_EXPORT Expected<void> convert_wmm_cof(const std::string& cof_text, const std::string& name,
                                             std::string* wmm, std::string* cof);

}  // namespace imucal
