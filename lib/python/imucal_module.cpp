// The Python module `imucal` (pybind11): NumPy arrays in, plain dicts out. Every long call
// (reading, fitting, judging, exporting) runs without the GIL, so Python threads calibrate in
// parallel; Python objects are only touched before and after.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <mutex>

#include <imucal/imucal.hpp>
#include <imucal/session.hpp>

namespace py = pybind11;
using namespace imucal;

namespace {

PyObject* g_error = nullptr;

[[noreturn]] void raise(const Error& e) {
  PyErr_SetString(g_error, e.message.c_str());
  throw py::error_already_set();
}

const Registry& registry() {
  static const Registry r = Registry::with_builtins();
  return r;
}

py::object from_json(const std::string& s) { return py::module_::import("json").attr("loads")(s); }

// f() with the GIL released: f must touch no Python object (the inputs are converted first).
template <class F>
auto without_gil(F&& f) {
  py::gil_scoped_release nogil;
  return f();
}

std::vector<Vec3> vectors(const py::array_t<double, py::array::c_style | py::array::forcecast>& a, const char* what) {
  if (a.ndim() != 2 || a.shape(1) != 3)
    raise(make_error(ErrorCode::kInvalidArgument, std::string(what) + ": expected an (N, 3) array, got shape " +
                                                      py::str(py::tuple(py::cast(std::vector<py::ssize_t>(a.shape(), a.shape() + a.ndim())))).cast<std::string>()));
  auto r = a.unchecked<2>();
  std::vector<Vec3> v(static_cast<std::size_t>(a.shape(0)));
  for (py::ssize_t i = 0; i < a.shape(0); ++i) v[static_cast<std::size_t>(i)] = Vec3(r(i, 0), r(i, 1), r(i, 2));
  return v;
}

// The result document of one fit, judged as imucal-batch judges it (coverage, firmware
// checks, tilt or heading error, advice) on the raw vectors it used.
py::object document(Expected<SensorResult> r, const char* input, std::span<const Vec3> raw_mag = {}) {
  if (!r) raise(r.error());
  const std::string json = without_gil([&] { return to_json(judged_result(registry(), std::move(*r), raw_mag, input, "python")); });
  return from_json(json);
}

// Gauss per unit of a magnetometer reading, as imucal-batch --mag-unit takes it.
double gauss_per(const std::string& unit) {
  if (unit == "gauss" || unit == "G") return 1.0;
  if (unit == "mG" || unit == "mgauss") return 1e-3;
  if (unit == "uT") return 1e-2;
  if (unit == "nT") return 1e-5;
  raise(make_error(ErrorCode::kInvalidArgument, "unit: unknown magnetometer unit '" + unit + "' (gauss, mG, uT or nT)"));
}

py::object calibrate_mag_py(const py::array_t<double, py::array::c_style | py::array::forcecast>& samples,
                            std::optional<double> field_gauss, const std::string& model, const std::string& solver,
                            const std::string& unit) {
  MagTaskOptions o;
  o.model = model;
  o.solver = solver;
  o.field_gauss = field_gauss;
  if (field_gauss) o.target_source = "user";
  std::string why;
  if (!o.is_valid(&why)) raise(make_error(ErrorCode::kInvalidArgument, why));
  const double to_gauss = gauss_per(unit);
  auto v = vectors(samples, "samples");
  for (Vec3& x : v) x *= to_gauss;  // the result is in gauss whatever the input's unit
  return document(without_gil([&] { return calibrate_mag_vectors(registry(), v, o); }), "(python: magnetometer samples)", v);
}

py::object calibrate_accel_points_py(const py::array_t<double, py::array::c_style | py::array::forcecast>& points, double gravity,
                                     const std::string& model, const std::string& solver) {
  AccelTaskOptions o;
  o.model = model;
  o.solver = solver;
  o.gravity_mps2 = gravity;
  std::vector<FeaturePoint> fp;
  for (const Vec3& v : vectors(points, "points")) {
    FeaturePoint p;
    p.mean = v;
    fp.push_back(p);
  }
  return document(without_gil([&] { return calibrate_accel_points(registry(), fp, o); }), "(python: feature points)");
}

// Times must be integer microseconds: float seconds cast to int64 would become 0, 1, 2, ...
py::array_t<std::int64_t> times_us(const py::object& obj) {
  const py::array t = py::module_::import("numpy").attr("asarray")(obj);
  const char k = t.dtype().kind();
  if (k != 'i' && k != 'u')
    raise(make_error(ErrorCode::kInvalidArgument,
                     "t_us must be integer microseconds, got dtype " + py::str(t.dtype()).cast<std::string>() +
                         " (seconds? pass (t_s * 1e6).round().astype(numpy.int64))"));
  return py::array_t<std::int64_t>::ensure(t);
}

std::vector<Sample> samples_of(const py::object& t_in, const py::array_t<double, py::array::c_style | py::array::forcecast>& v,
                               SensorKind kind, const char* what) {
  const auto vec = vectors(v, what);
  const py::array_t<std::int64_t> t_us = times_us(t_in);
  if (t_us.ndim() != 1 || static_cast<std::size_t>(t_us.shape(0)) != vec.size())
    raise(make_error(ErrorCode::kInvalidArgument, std::string(what) + ": t_us must be 1-D with one time per row"));
  auto t = t_us.unchecked<1>();
  std::vector<Sample> s(vec.size());
  for (std::size_t i = 0; i < vec.size(); ++i) s[i] = Sample{t(static_cast<py::ssize_t>(i)), SensorId{kind, 0}, vec[i]};
  return s;
}

py::object calibrate_accel_py(const py::object& t_us, const py::array_t<double, py::array::c_style | py::array::forcecast>& accel,
                              std::optional<py::array_t<double, py::array::c_style | py::array::forcecast>> gyro, double gravity,
                              const std::string& model) {
  AccelTaskOptions o;
  o.model = model;
  o.gravity_mps2 = gravity;
  const auto a = samples_of(t_us, accel, SensorKind::kAccel, "accel");
  std::vector<Sample> g;
  if (gyro) g = samples_of(t_us, *gyro, SensorKind::kGyro, "gyro");
  return document(without_gil([&] { return calibrate_accel(registry(), a, g, o); }), "(python: accelerometer recording)");
}

// Firmware parameters from a result dict (calibrate_mag(), calibrate_accel(), Session.finish()).
std::string export_py(const py::dict& result, const std::string& exporter, bool project) {
  const std::string text = py::module_::import("json").attr("dumps")(result).cast<std::string>();
  auto t = without_gil([&]() -> Expected<std::string> {
    auto r = result_from_json(text);
    if (!r) return r.error();
    auto ex = registry().exporter(exporter);
    if (!ex) return ex.error();
    return (*ex)->render(*r, ExportOptions{project});
  });
  if (!t) raise(t.error());
  return *t;
}

// One stream's samples as flat arrays, gathered without the GIL.
struct StreamArrays {
  std::vector<std::int64_t> t_us;
  std::vector<double> xyz;  // row-major (n, 3)
};

// The samples split by stream, in (sensor kind, instance) order.
std::map<std::pair<int, int>, StreamArrays> split_streams(const std::vector<Sample>& samples) {
  std::map<std::pair<int, int>, std::size_t> count;
  for (const Sample& s : samples) ++count[{static_cast<int>(s.id.kind), s.id.instance}];
  std::map<std::pair<int, int>, StreamArrays> by;
  for (const auto& [key, n] : count) by[key].t_us.reserve(n), by[key].xyz.reserve(3 * n);
  for (const Sample& s : samples) {
    StreamArrays& a = by[{static_cast<int>(s.id.kind), s.id.instance}];
    a.t_us.push_back(s.t_us);
    for (Eigen::Index k = 0; k < 3; ++k) a.xyz.push_back(s.value(k));
  }
  return by;
}

// A NumPy array owning the vector (no copy).
template <class T>
py::array_t<T> owned_array(std::vector<T>&& v, std::vector<py::ssize_t> shape) {
  auto* heap = new std::vector<T>(std::move(v));
  const py::capsule owner(heap, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), heap->data(), owner);
}

py::dict stream_dict(const SensorId& id, StreamArrays&& a, const std::vector<StreamInfo>& infos) {
  py::dict d;
  d["sensor"] = std::string(to_string(id.kind));
  d["instance"] = id.instance;
  d["source"] = "";
  d["calibrated"] = false;
  for (const StreamInfo& si : infos)
    if (si.id == id)
      d["source"] = si.source, d["source_instance"] = si.source_instance, d["calibrated"] = si.calibrated, d["device_id"] = si.device_id;
  const auto n = static_cast<py::ssize_t>(a.t_us.size());
  d["t_us"] = owned_array(std::move(a.t_us), {n});
  d["values"] = owned_array(std::move(a.xyz), {n, 3});
  return d;
}

// Everything a reader pushes, with the motors' throttle (the flight fit's interference when no
// current is logged) and the vehicle's attitude by source (a flight log's).
class LogBuffer final : public SampleBuffer {
 public:
  struct Track {
    std::vector<std::int64_t> t_us;
    std::vector<double> q;  // row-major (n, 4): w, x, y, z, body to NED
  };
  void on_attitude(const AttitudeSample& a) override {
    Track& t = attitude[std::string(a.source)];
    t.t_us.push_back(a.t_us);
    for (double c : {a.body_to_ned.w(), a.body_to_ned.x(), a.body_to_ned.y(), a.body_to_ned.z()}) t.q.push_back(c);
  }
  void on_throttle(const ThrottleSample& t) override { throttle.push_back(t); }
  std::map<std::string, Track> attitude;
  std::vector<ThrottleSample> throttle;
};

py::dict read_log_py(const std::string& path, const std::string& format) {
  LogBuffer buf;
  std::map<std::pair<int, int>, StreamArrays> by;
  bool none = true;
  auto f = without_gil([&] {
    auto r = read_file(registry(), path, buf, ReaderOptions{}, format);
    none = buf.samples().empty();
    if (r) by = split_streams(buf.samples());
    std::vector<Sample>().swap(buf.samples());  // the arrays hold them now
    return r;
  });
  if (!f) raise(f.error());
  if (!buf.fatal().empty() && none) raise(make_error(ErrorCode::kFormat, path + ": " + buf.fatal()));
  py::list streams;
  for (auto& [key, arrays] : by) streams.append(stream_dict(SensorId{static_cast<SensorKind>(key.first), key.second}, std::move(arrays), buf.streams()));
  py::dict out;
  out["format"] = *f;
  out["streams"] = streams;
  out["params"] = py::cast(buf.params());
  out["info"] = py::cast(buf.info());
  py::list fixes;
  for (const GeoFix& g : buf.fixes()) {
    py::dict d;
    d["t_us"] = g.t_us, d["lat_deg"] = g.lat_deg, d["lon_deg"] = g.lon_deg, d["alt_m"] = g.alt_m, d["fix_type"] = g.fix_type;
    d["utc_us"] = g.utc_us;
    fixes.append(d);
  }
  out["fixes"] = fixes;
  std::vector<std::int64_t> tt;
  std::vector<double> tv;
  for (const ThrottleSample& t : buf.throttle) tt.push_back(t.t_us), tv.push_back(t.throttle);
  out["throttle"] = py::dict(py::arg("t_us") = tt, py::arg("throttle") = tv);
  py::dict attitude;
  for (auto& [source, t] : buf.attitude) {
    const auto n = static_cast<py::ssize_t>(t.t_us.size());
    py::dict d;
    d["t_us"] = owned_array(std::move(t.t_us), {n});
    d["q"] = owned_array(std::move(t.q), {n, 4});
    attitude[py::str(source)] = d;
  }
  out["attitude"] = attitude;
  out["warnings"] = py::cast(buf.warnings());
  return out;
}

py::object expected_field_py(double lat, double lon, double alt_m, std::optional<std::string> date, const std::string& field_model) {
  GeoPosition p;
  p.lat_deg = lat, p.lon_deg = lon, p.alt_m = alt_m, p.source = "user";
  if (date) {
    auto y = parse_year(*date);
    if (!y) raise(y.error());
    p.year = *y;
  }
  auto model = field_model_from_string(field_model);
  if (!model) raise(model.error());
  auto f = without_gil([&] { return expected_field(p, *model); });  // the first call loads the WMM
  if (!f) raise(f.error());
  return from_json(field_to_json(*f, p));
}

// imucal-batch's whole pipeline on one file; options by name as the C API takes them. The GIL
// is released while it runs, so threads calibrate files in parallel.
py::object calibrate_file_py(const std::string& path, const py::kwargs& options) {
  const std::string json = py::module_::import("json").attr("dumps")(options).cast<std::string>();
  auto o = pipeline_options_from_json(json);
  if (!o) raise(o.error());
  auto doc = without_gil([&]() -> Expected<std::string> {
    auto r = calibrate_input(registry(), path, *o);
    if (!r) return r.error();
    return to_json(*r);
  });
  if (!doc) raise(doc.error());
  return from_json(*doc);
}

// imucal-batch --combine: several logs of one vehicle into one result document.
py::object calibrate_combined_py(const std::vector<std::string>& paths, const py::kwargs& options) {
  const std::string json = py::module_::import("json").attr("dumps")(options).cast<std::string>();
  auto o = pipeline_options_from_json(json);
  if (!o) raise(o.error());
  auto doc = without_gil([&]() -> Expected<std::string> {
    auto r = calibrate_combined(registry(), paths, *o);
    if (!r) return r.error();
    return to_json(*r);
  });
  if (!doc) raise(doc.error());
  return from_json(*doc);
}

// The session, holding its registry and the last result.
class PySession {
  // f(session) without the GIL (a fit in poll or finish does not stop other Python threads)
  // and under the session's own lock, since the GIL no longer keeps two threads apart. The
  // GIL is released before the lock is taken, so a thread waiting for the lock holds no GIL.
  template <class F>
  auto locked(F&& f) {
    return without_gil([&] {
      const std::lock_guard<std::mutex> lock(mutex_);
      return f(*s_);
    });
  }
  static Error no_result() { return make_error(ErrorCode::kInvalidArgument, "no result yet: call finish() first"); }
  Expected<ParamSet> parameters_of(const Session& s) const {
    if (!result_) return no_result();
    return s.parameters_for(*result_);
  }
  template <class T>
  static T value(Expected<T> e) {
    if (!e) raise(e.error());
    return std::move(*e);
  }

 public:
  PySession(bool talk, int target_sysid, double hold_s, std::optional<double> lat, std::optional<double> lon, double alt_m,
            const std::string& accel_model, const std::string& mag_model) {
    SessionOptions o;
    o.talk = talk;
    o.target_sysid = target_sysid;
    o.hold_s = hold_s;
    o.accel.model = accel_model;
    o.mag.model = mag_model;
    if (lat.has_value() != lon.has_value()) raise(make_error(ErrorCode::kInvalidArgument, "lat and lon go together"));
    if (lat) {
      GeoPosition p;
      p.lat_deg = *lat, p.lon_deg = *lon, p.alt_m = alt_m, p.source = "user";
      o.position = p;
    }
    for (const std::string& m : {accel_model, mag_model})
      if (auto x = registry().model(m); !x) raise(x.error());
    s_ = std::make_unique<Session>(registry(), o);
  }
  void feed(const py::bytes& b, std::int64_t now_us) {
    const std::string_view v = b;  // b outlives the call
    locked([&](Session& s) { s.feed(std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(v.data()), v.size()), now_us); });
  }
  py::bytes poll(std::int64_t now_us) {
    const auto out = locked([&](Session& s) { return s.poll(now_us); });
    return py::bytes(reinterpret_cast<const char*>(out.data()), out.size());
  }
  py::object snapshot() { return from_json(locked([](Session& s) { return snapshot_to_json(s.snapshot()); })); }
  void set_phase(const std::string& p) {
    SessionPhase phase = SessionPhase::kAccel;
    if (p == "accelerometer") phase = SessionPhase::kAccel;
    else if (p == "magnetometer") phase = SessionPhase::kMag;
    else if (p == "finished") phase = SessionPhase::kFinished;
    else raise(make_error(ErrorCode::kInvalidArgument, "phase must be accelerometer, magnetometer or finished, not '" + p + "'"));
    locked([&](Session& s) { s.set_phase(phase); });
  }
  py::object finish() {
    return from_json(locked([&](Session& s) {
      result_ = s.finish();
      return to_json(*result_);
    }));
  }
  std::string export_(const std::string& exporter) {
    auto t = locked([&](Session&) -> Expected<std::string> {
      if (!result_) return no_result();
      auto ex = registry().exporter(exporter);
      if (!ex) return ex.error();
      return (*ex)->render(*result_, ExportOptions{true});
    });
    if (!t) raise(t.error());
    return *t;
  }
  ParamSet parameters() { return value(locked([&](Session& s) { return parameters_of(s); })); }
  std::string backup() {
    return value(locked([&](Session& s) -> Expected<std::string> {
      auto p = parameters_of(s);
      if (!p) return p.error();
      std::vector<std::string> names;
      for (const auto& [k, v] : *p) names.push_back(k);
      return s.backup_text(names);
    }));
  }
  void write(std::optional<ParamSet> params) {
    auto w = locked([&](Session& s) -> Expected<void> {
      if (params) return s.write_parameters(*params);
      auto p = parameters_of(s);
      if (!p) return p.error();
      return s.write_parameters(*p);
    });
    if (!w) raise(w.error());
  }
  py::bytes recording() {
    const auto r = locked([](Session& s) { return s.recording(); });
    return py::bytes(reinterpret_cast<const char*>(r.data()), r.size());
  }
  void accept() { locked([](Session& s) { s.accept_phase(); }); }
  void discard_last() { locked([](Session& s) { s.discard_last_point(); }); }
  void link_lost(const std::string& why, std::int64_t now_us) { locked([&](Session& s) { s.link_lost(why, now_us); }); }
  void link_restored(const std::string& what, std::int64_t now_us) { locked([&](Session& s) { s.link_restored(what, now_us); }); }

 private:
  std::unique_ptr<Session> s_;
  std::optional<InputResult> result_;
  std::mutex mutex_;
};

}  // namespace

PYBIND11_MODULE(_imucal, m) {
  m.doc() = "imucal: accelerometer and magnetometer calibration (libimucal)";
  static py::exception<std::runtime_error> err(m, "Error", PyExc_ValueError);
  g_error = err.ptr();
  m.def("version", [] { return std::string(version()); });
  m.def("calibrate_mag", &calibrate_mag_py, py::arg("samples"), py::arg("field_gauss") = py::none(), py::arg("model") = "ellipsoid",
        py::arg("solver") = "ceres_lm", py::arg("unit") = "gauss",
        "Magnetometer from raw vectors ((N, 3) in `unit`: gauss (default), mG, uT or nT; converted to gauss). "
        "field_gauss None: normalised to the mean norm (the course). Returns the result document (dict) with one "
        "calibration: M, b (calibrated = M (raw + b), gauss), params, sigma, residual, quality (coverage, checks, "
        "heading error, advice), ...");
  m.def("export", &export_py, py::arg("result"), py::arg("exporter"), py::arg("project") = false,
        "A result dict (from calibrate_mag, calibrate_accel, calibrate_accel_points or Session.finish) as 'px4', "
        "'ardupilot' or 'json' parameter text. project: drop what the firmware cannot store instead of refusing.");
  m.def("calibrate_accel_points", &calibrate_accel_points_py, py::arg("points"), py::arg("gravity") = kStandardGravity_mps2,
        py::arg("model") = "diag_k", py::arg("solver") = "ceres_lm",
        "Accelerometer from still feature points ((N, 3), m/s^2, one mean per pose). The result has quality "
        "(firmware checks, tilt error, advice).");
  m.def("calibrate_accel", &calibrate_accel_py, py::arg("t_us"), py::arg("accel"), py::arg("gyro") = py::none(),
        py::arg("gravity") = kStandardGravity_mps2, py::arg("model") = "diag_k",
        "Accelerometer from a recording: t_us integer microseconds (float seconds are refused), accel (N, 3) m/s^2, "
        "gyro (N, 3) rad/s at the same times (helps find the holds). Still holds are detected, then fitted; the "
        "result has quality.");
  m.def("calibrate_file", &calibrate_file_py, py::arg("path"),
        "Calibrates a recorded file as imucal-batch does; the result document (dict) of docs/json-schema.md. Options by name: "
        "sensors=['accel', 'mag'], format, accel_model, mag_model, lat_deg and lon_deg, alt_m, date, gravity_mps2, field_gauss.");
  m.def("calibrate_combined", &calibrate_combined_py, py::arg("paths"),
        "Several logs of one vehicle into one magnetometer flight fit per compass (imucal-batch --combine); the result "
        "document, with combined_inputs and each calibration's combined list. Options as calibrate_file.");
  m.def("read_log", &read_log_py, py::arg("path"), py::arg("format") = "",
        "Reads any log imucal-batch reads: {format, streams: [{sensor, instance, source, calibrated, t_us, values}], params, info, fixes, "
        "throttle: {t_us, throttle}, attitude: {source: {t_us, q (n, 4: w, x, y, z, body to NED)}}, warnings}.");
  m.def("expected_field", &expected_field_py, py::arg("lat_deg"), py::arg("lon_deg"), py::arg("alt_m") = 0.0, py::arg("date") = py::none(),
        py::arg("field_model") = "wmm",
        "The field of the date's WMM epoch (field_model \"wmmhr\": with the crustal field) and normal gravity: F_nT, H_nT, "
        "X_nT, Y_nT, Z_nT, I_deg, D_deg, g_mps2, model, date, ...");
  py::class_<PySession>(m, "Session", "A live calibration session (see imucal/session.hpp): feed it the vehicle's bytes, poll it, send what poll returns.")
      .def(py::init<bool, int, double, std::optional<double>, std::optional<double>, double, const std::string&, const std::string&>(),
           py::arg("talk") = true, py::arg("target_sysid") = -1, py::arg("hold_s") = imucal::SessionOptions{}.hold_s, py::arg("lat") = py::none(),
           py::arg("lon") = py::none(), py::arg("alt_m") = 0.0, py::arg("accel_model") = "diag_k", py::arg("mag_model") = "ellipsoid")
      .def("feed", &PySession::feed, py::arg("data"), py::arg("now_us"), "Bytes received from the vehicle at now_us (microseconds).")
      .def("poll", &PySession::poll, py::arg("now_us"), "Advances timers and fits; returns the bytes to send.")
      .def("snapshot", &PySession::snapshot, "Everything a screen draws, as a dict.")
      .def("set_phase", &PySession::set_phase, py::arg("phase"))
      .def("accept", &PySession::accept, "Ends the current phase now (the 'a' key).")
      .def("discard_last", &PySession::discard_last, "Drops the last accelerometer point (the 'd' key).")
      .def("link_lost", &PySession::link_lost, py::arg("why"), py::arg("now_us"),
           "Tells the session the link went down at now_us (microseconds, the clock of feed/poll); why is shown "
           "to the user ('USB unplugged'). Collection pauses; nothing is lost.")
      .def("link_restored", &PySession::link_restored, py::arg("what"), py::arg("now_us"),
           "The link is back at now_us (microseconds); what names it ('/dev/ttyACM0'). Collection resumes.")
      .def("finish", &PySession::finish, "Fits everything collected; the result document (dict).")
      .def("export", &PySession::export_, py::arg("exporter"), "The finished result as 'px4', 'ardupilot' or 'json' text.")
      .def("parameters", &PySession::parameters, "The finished result as the detected firmware's parameters (name -> value).")
      .def("backup", &PySession::backup, "The vehicle's current values of those parameters, as a .params text.")
      .def("write", &PySession::write, py::arg("params") = py::none(), "Writes (default: parameters()) to the vehicle; progress in snapshot()['write'].")
      .def("recording", &PySession::recording, "Every frame so far as tlog bytes.");
}
