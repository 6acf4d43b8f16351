// MATLAB files as MATLAB writes them: v5 and 7.3 (HDF5), written here with matio's own API,
// global variables, 3xN/Nx3 and time-first [t x y z] layouts. Values and times come back as
// written; a magnetometer sphere with a known offset is calibrated back to it.
#include <gtest/gtest.h>
#include <matio.h>

#include <cmath>
#include <random>

#include "imucal/imucal.hpp"
#include "support/test_util.hpp"

namespace imucal {
namespace {

// A column-major rows x cols double matrix named `name`, written as `version` (MAT_FT_MAT5 or MAT_FT_MAT73).
bool write_mat(const std::string& path, mat_ft version, const char* name, std::size_t rows, std::size_t cols,
               std::vector<double> data, int flags = MAT_F_GLOBAL) {
  std::remove(path.c_str());
  mat_t* m = Mat_CreateVer(path.c_str(), nullptr, version);
  if (m == nullptr) return false;
  std::size_t dims[2] = {rows, cols};
  matvar_t* v = Mat_VarCreate(name, MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, data.data(), flags);
  const bool ok = v != nullptr && Mat_VarWrite(m, v, MAT_COMPRESSION_NONE) == 0;
  Mat_VarFree(v);
  Mat_Close(m);
  return ok;
}

// N x 4 [t x y z]: a 0.5 gauss field turned through every direction, offset by -b, at 100 Hz.
std::vector<double> mag_sphere_txyz(std::size_t n, const Vec3& b, bool rows_time_first) {
  std::mt19937_64 rng(8);
  std::normal_distribution<double> g(0, 1);
  std::vector<double> d(n * 4);
  for (std::size_t i = 0; i < n; ++i) {
    const Vec3 u = Vec3(g(rng), g(rng), g(rng)).normalized();
    const double row[4] = {0.01 * static_cast<double>(i), 0.5 * u.x() - b.x(), 0.5 * u.y() - b.y(), 0.5 * u.z() - b.z()};
    for (std::size_t c = 0; c < 4; ++c) d[rows_time_first ? i * 4 + c : c * n + i] = row[c];  // 4xN or Nx4, column-major
  }
  return d;
}

TEST(MatReader, ReadsMatlab73TimeFirstGlobals) {
  const Registry reg = Registry::with_builtins();
  const Vec3 b(0.1, -0.05, 0.2);
  for (mat_ft version : {MAT_FT_MAT73, MAT_FT_MAT5}) {
    for (bool four_by_n : {false, true}) {
      const std::string p = test::tmp_path(std::string("txyz_") + (version == MAT_FT_MAT73 ? "73" : "5") + (four_by_n ? "_4xn" : "_nx4") + ".mat");
      const std::size_t n = 3000;
      const std::vector<double> d = mag_sphere_txyz(n, b, four_by_n);
      ASSERT_TRUE(write_mat(p, version, "mag", four_by_n ? 4 : n, four_by_n ? n : 4, d)) << p;
      SampleBuffer buf;
      auto f = read_file(reg, p, buf);
      ASSERT_TRUE(f) << f.error().message;
      ASSERT_TRUE(buf.fatal().empty()) << p << ": " << buf.fatal();
      ASSERT_EQ(buf.samples().size(), n) << p;
      for (std::size_t i : {std::size_t{0}, std::size_t{1234}, n - 1}) {
        const Sample& s = buf.samples()[i];
        EXPECT_EQ(s.id.kind, SensorKind::kMag);
        EXPECT_EQ(s.t_us, static_cast<std::int64_t>(std::llround(0.01 * static_cast<double>(i) * 1e6)));
        const double* row = four_by_n ? &d[i * 4] : nullptr;
        for (int a = 0; a < 3; ++a) EXPECT_EQ(s.value(a), four_by_n ? row[a + 1] : d[static_cast<std::size_t>(a + 1) * n + i]);
      }
      MagTaskOptions mo;
      mo.field_gauss = 0.5;
      auto r = calibrate_mag(reg, buf.samples(), mo);
      ASSERT_TRUE(r) << r.error().message;
      EXPECT_LT((r->calibration.affine.b - b).norm(), 1e-9) << p;
    }
  }
}

TEST(MatReader, Matlab73ThreeColumnsAndBadTimeColumns) {
  const Registry reg = Registry::with_builtins();
  const std::string p = test::tmp_path("acc73.mat");
  std::vector<double> acc{0, 0, -9.8, 9.8, 0, 0, 0, 9.8, 0, 0, -9.8, 0};  // 3x4: four poses, columns
  ASSERT_TRUE(write_mat(p, MAT_FT_MAT73, "AccRaw", 3, 4, acc, 0));
  SampleBuffer a;
  ASSERT_TRUE(read_file(reg, p, a));
  ASSERT_EQ(a.features().size(), 4u) << a.fatal();
  EXPECT_EQ(a.features()[1].mean, Vec3(9.8, 0, 0));
  // Four columns whose first does not rise are not [t x y z]: said so, nothing guessed.
  const std::string q = test::tmp_path("notime73.mat");
  // 5x4, column-major: the first column 0.3, 0.2, ... falls.
  ASSERT_TRUE(write_mat(q, MAT_FT_MAT73, "mag", 5, 4, {0.3, 0.2, 0.1, 0.0, -0.1, 1, 1, 1, 1, 1, 2, 2, 2, 2, 2, 3, 3, 3, 3, 3}));
  SampleBuffer m;
  read_file(reg, q, m);
  EXPECT_NE(m.fatal().find("not a rising time"), std::string::npos) << m.fatal();
}

// An N x 3 stream without time is read as N averaged poses, as the course's files are, but said
// so: 10787 rows once became 10787 feature points without a word.
TEST(MatReader, ManyVectorsWithoutTimeAreWarnedAbout) {
  const Registry reg = Registry::with_builtins();
  const std::string p = test::tmp_path("acc_stream.mat");
  const std::size_t n = 1000;
  std::vector<double> d(n * 3);
  for (std::size_t i = 0; i < n; ++i) d[2 * n + i] = -9.8;  // N x 3, column-major: z column
  ASSERT_TRUE(write_mat(p, MAT_FT_MAT5, "acc", n, 3, d));
  SampleBuffer a;
  ASSERT_TRUE(read_file(reg, p, a));
  ASSERT_EQ(a.features().size(), n) << a.fatal();
  std::string w;
  for (const std::string& x : a.warnings()) w += x + "\n";
  EXPECT_NE(w.find("variable 'acc' (1000 x 3) has no time column: its 1000 vectors are taken as averaged still poses"), std::string::npos)
      << w;
  EXPECT_NE(w.find("[t x y z]"), std::string::npos) << w;
  // The course's few poses are not warned about.
  ASSERT_TRUE(write_mat(p, MAT_FT_MAT5, "AccRaw", 3, 4, {0, 0, -9.8, 9.8, 0, 0, 0, 9.8, 0, 0, -9.8, 0}));
  SampleBuffer c;
  ASSERT_TRUE(read_file(reg, p, c));
  EXPECT_TRUE(c.warnings().empty()) << c.warnings().front();
}

}  // namespace
}  // namespace imucal
