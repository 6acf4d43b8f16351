// The "thermal" section of the result JSON (docs/json-schema.md).
#include "report/thermal_json.hpp"

namespace imucal::detail {

namespace {

nlohmann::ordered_json rows(const Eigen::MatrixXd& m) {
  nlohmann::ordered_json out = nlohmann::ordered_json::array();
  for (int a = 0; a < m.rows(); ++a) {
    nlohmann::ordered_json row = nlohmann::ordered_json::array();
    for (int k = 0; k < m.cols(); ++k) row.push_back(m(a, k));
    out.push_back(row);
  }
  return out;
}

}  // namespace

nlohmann::ordered_json thermal_json(const InputResult& r) {
  using json = nlohmann::ordered_json;
  json fits = json::array();
  for (const ThermalResult& t : r.thermal) {
    json blocks = json::array();
    for (const ThermalBlock& b : t.blocks) {
      json mean = json::array();
      for (int a = 0; a < t.poly.axes(); ++a) mean.push_back(b.mean(a));
      blocks.push_back({{"t_s", b.t_s}, {"temp_degc", b.temp_degc}, {"mean", mean}, {"samples", b.samples}, {"orientation", b.group}});
    }
    json change = json::array();
    for (int a = 0; a < t.poly.axes(); ++a) change.push_back(t.change(a));
    fits.push_back({{"sensor", std::string(to_string(t.sensor))},
                    {"instance", t.instance},
                    {"device_id", t.device_id},
                    {"unit", t.unit},
                    {"order", t.poly.order()},
                    {"tref_degc", t.poly.tref_degc},
                    {"tmin_degc", t.poly.tmin_degc},
                    {"tmax_degc", t.poly.tmax_degc},
                    {"coefficients", rows(t.poly.coeff)},
                    {"sigma", rows(t.sigma)},
                    {"zero_at_degc", t.zero_at_degc},
                    {"zero_at_source", t.zero_at_source},
                    {"change", change},
                    {"residual_rms", t.residual_rms},
                    {"samples", t.samples},
                    {"duration_s", t.duration_s},
                    {"still_fraction", t.still_fraction},
                    {"orientations", t.orientations},
                    {"notes", t.notes},
                    {"blocks", blocks}});
  }
  json refused = json::array();
  for (const ThermalRefusal& f : r.thermal_refused) refused.push_back({{"sensor", f.sensor}, {"message", f.reason}});
  return {{"reason", r.thermal_reason}, {"fits", fits}, {"refused", refused}};
}

}  // namespace imucal::detail
