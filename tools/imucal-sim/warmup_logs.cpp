#include "warmup_logs.hpp"

#include <cstring>
#include <fmt/format.h>

#include "log_bytes.hpp"

namespace imucal::sim {

std::string warmup_ulog(const WarmupRecording& w) {
  UlogOut u;
  const std::uint32_t imu_id = 2490378;
  u.key_value('I', "char[3] sys_name", "PX4");
  u.param<std::int32_t>("int32_t", "SDLOG_PROFILE", 5);  // default + thermal calibration (bit 2)
  for (const char* k : {"TC_A_ENABLE", "TC_G_ENABLE", "TC_B_ENABLE"}) u.param<std::int32_t>("int32_t", k, 0);
  u.param<std::int32_t>("int32_t", "CAL_ACC0_ID", static_cast<std::int32_t>(imu_id));
  u.param<std::int32_t>("int32_t", "CAL_GYRO0_ID", static_cast<std::int32_t>(imu_id));
  u.param<float>("float", "CAL_ACC0_TEMP", 25.0f);
  const std::string imu_fields = ":uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float x;float y;float z;"
                                 "float temperature;uint32_t error_count;uint8_t[7] _padding0";
  u.msg('F', "sensor_accel" + imu_fields);
  u.msg('F', "sensor_gyro" + imu_fields);
  u.msg('F', "sensor_baro:uint64_t timestamp;uint64_t timestamp_sample;uint32_t device_id;float pressure;float temperature;"
             "uint32_t error_count;uint8_t[4] _padding0");
  const char* topics[3] = {"sensor_accel", "sensor_gyro", "sensor_baro"};
  for (std::uint16_t i = 0; i < 3; ++i) {
    std::string a(1, '\0');
    put(a, i);
    u.msg('A', a + topics[i]);
  }
  std::size_t b = 0;
  for (std::size_t k = 0; k < w.accel.size(); ++k) {
    const double temp = w.temperature[k].temp_degc;
    for (std::uint16_t i = 0; i < 2; ++i) {
      const Sample& x = i == 0 ? w.accel[k] : w.gyro[k];
      std::string d;
      put(d, i);
      put<std::uint64_t>(d, static_cast<std::uint64_t>(x.t_us));
      put<std::uint64_t>(d, static_cast<std::uint64_t>(x.t_us));
      put(d, imu_id);
      for (int a = 0; a < 3; ++a) put(d, static_cast<float>(x.value(a)));
      put(d, static_cast<float>(temp));
      put<std::uint32_t>(d, 0);  // PX4 does not log a format's trailing padding
      u.msg('D', d);
    }
    for (; b < w.baro.size() && w.baro[b].t_us <= w.accel[k].t_us; ++b) {
      const BaroReading& r = w.baro[b];
      std::string d;
      put<std::uint16_t>(d, 2);
      put<std::uint64_t>(d, static_cast<std::uint64_t>(r.t_us));
      put<std::uint64_t>(d, static_cast<std::uint64_t>(r.t_us));
      put(d, r.device_id);
      put(d, static_cast<float>(r.pressure_pa));
      put(d, static_cast<float>(r.temp_degc));
      put<std::uint32_t>(d, 0);
      u.msg('D', d);
    }
  }
  return std::move(u.bytes());
}

ArduPilotTcal example_active_tcal(const WarmupRecording& w) {
  ArduPilotTcal t;
  t.tmin_degc = 15, t.tmax_degc = 50;
  // Roughly the truth's shape, wrong by a good part: what an earlier learning run may have left.
  for (int k = 1; k <= 3; ++k) {
    t.accel_coeff.col(k - 1) = 0.6 * w.truth.accel.col(k);
    t.gyro_coeff.col(k - 1) = 1.4 * w.truth.gyro.col(k);
  }
  return t;
}

std::string warmup_dataflash(const WarmupRecording& w, const ArduPilotWarmupState& fw) {
  DataflashOut d;
  d.fmt(64, 31, "PARM", "QNf", "TimeUS,Name,Value");
  d.fmt(65, 75, "MSG", "QZ", "TimeUS,Message");
  d.fmt(66, 54, "IMU", "QBffffffIIfBBHH", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz");
  d.fmt(67, 24, "BARO", "QBfff", "TimeUS,I,Alt,Press,Temp");
  auto text = [&](const std::string& m) {
    std::string p;
    put<std::uint64_t>(p, 0);
    put_text(p, m, 64);
    d.msg(65, p);
  };
  auto param = [&](const std::string& name, double v) {
    std::string p;
    put<std::uint64_t>(p, 0);
    put_text(p, name, 16);
    put(p, static_cast<float>(v));
    d.msg(64, p);
  };
  text("ArduCopter V4.5.7 (2a3dc4b7)");
  const char* ax = "XYZ";
  param("AHRS_ORIENTATION", 0);
  for (int a = 0; a < 3; ++a) {
    param(fmt::format("INS_ACCOFFS_{}", ax[a]), fw.accel_offs(a));
    param(fmt::format("INS_ACCSCAL_{}", ax[a]), fw.accel_scal(a));
    param(fmt::format("INS_GYROFFS_{}", ax[a]), fw.gyro_offs(a));
  }
  param("INS_ACC_ID", 3408418);
  param("INS_GYR_ID", 3408418);
  param("INS_ACC1_CALTEMP", fw.accel_cal_temp_degc);
  param("INS_GYR1_CALTEMP", fw.gyro_cal_temp_degc);
  param("INS_TCAL1_ENABLE", fw.tcal ? 1 : 0);
  if (fw.tcal) {
    param("INS_TCAL1_TMIN", fw.tcal->tmin_degc);
    param("INS_TCAL1_TMAX", fw.tcal->tmax_degc);
    for (int k = 0; k < 3; ++k)
      for (int a = 0; a < 3; ++a) {
        param(fmt::format("INS_TCAL1_ACC{}_{}", k + 1, ax[a]), 1e6 * fw.tcal->accel_coeff(a, k));
        param(fmt::format("INS_TCAL1_GYR{}_{}", k + 1, ax[a]), 1e6 * fw.tcal->gyro_coeff(a, k));
      }
  }
  std::size_t b = 0;
  for (std::size_t k = 0; k < w.accel.size(); ++k) {
    const double temp = w.temperature[k].temp_degc;
    Vec3 a = w.accel[k].value, g = w.gyro[k].value;
    if (fw.tcal) {
      a -= fw.tcal->correction(fw.tcal->accel_coeff, temp, fw.accel_cal_temp_degc);
      g -= fw.tcal->correction(fw.tcal->gyro_coeff, temp, fw.gyro_cal_temp_degc);
    }
    a = (a - fw.accel_offs).cwiseProduct(fw.accel_scal);
    g -= fw.gyro_offs;
    std::string p;
    put<std::uint64_t>(p, static_cast<std::uint64_t>(w.accel[k].t_us));
    put<std::uint8_t>(p, 0);
    for (int i = 0; i < 3; ++i) put(p, static_cast<float>(g(i)));
    for (int i = 0; i < 3; ++i) put(p, static_cast<float>(a(i)));
    put<std::uint32_t>(p, 0);
    put<std::uint32_t>(p, 0);
    put(p, static_cast<float>(temp));
    put<std::uint8_t>(p, 1);
    put<std::uint8_t>(p, 1);
    put<std::uint16_t>(p, 1000);
    put<std::uint16_t>(p, 1000);
    d.msg(66, p);
    for (; b < w.baro.size() && w.baro[b].t_us <= w.accel[k].t_us; ++b) {
      std::string q;
      put<std::uint64_t>(q, static_cast<std::uint64_t>(w.baro[b].t_us));
      put<std::uint8_t>(q, 0);
      put(q, 0.0f);
      put(q, static_cast<float>(w.baro[b].pressure_pa));
      put(q, static_cast<float>(w.baro[b].temp_degc));
      d.msg(67, q);
    }
  }
  return std::move(d.bytes());
}

std::string warmup_truth_json(const WarmupRecording& w) {
  auto rows = [](const auto& m) {
    std::string s = "[";
    for (int r = 0; r < m.rows(); ++r) {
      s += r ? ", [" : "[";
      for (int c = 0; c < m.cols(); ++c) s += fmt::format("{}{:.10g}", c ? ", " : "", m(r, c));
      s += "]";
    }
    return s + "]";
  };
  const ThermalTruth& t = w.truth;
  return fmt::format("{{\"tref_degc\": {}, \"accel_mps2\": {}, \"gyro_rps\": {}, \"baro_pa\": {}, \"earth_rate_rps\": [{}, {}, {}], "
                     "\"note\": \"offset(T) = sum c_k (T - tref)^k per axis, raw frame; the gyro reads earth_rate_rps on top\"}}\n",
                     t.tref_degc, rows(t.accel), rows(t.gyro), rows(t.baro), t.earth_rate_rps.x(), t.earth_rate_rps.y(),
                     t.earth_rate_rps.z());
}

}  // namespace imucal::sim
