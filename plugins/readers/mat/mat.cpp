#include "plugins/readers/mat/mat.hpp"

#include <fmt/format.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <string>

#include "imucal/registry.hpp"
#include "plugins/readers/mat/matio_lazy.hpp"

namespace imucal {
namespace {

std::string lower(std::string s) {
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return std::tolower(c); });
  return s;
}

std::string fmt_time_error(const std::string& name, std::size_t k, double before, double t) {
  return "variable '" + name + "' has 4 columns but the first is not a rising time (row " + std::to_string(k + 1) + ": " +
         std::to_string(t) + " after " + std::to_string(before) + "); imucal reads [t x y z] with t in seconds";
}

bool numeric(const matvar_t* v) {
  return v != nullptr && v->rank == 2 && v->isComplex == 0 && v->class_type != MAT_C_CELL && v->class_type != MAT_C_STRUCT &&
         v->class_type != MAT_C_CHAR && v->class_type != MAT_C_SPARSE;
}

// More averaged poses than anyone holds by hand (the course's files have a few dozen): a stream.
constexpr std::size_t kMaxHandPoses = 200;

// A matrix of vectors: 3xN or Nx3, or 4xN / Nx4 with time first ([t x y z], seconds).
bool is_3xn(const matvar_t* v) {
  return numeric(v) && (v->dims[0] == 3 || v->dims[1] == 3 || v->dims[0] == 4 || v->dims[1] == 4);
}

// matio reads 7.3 files through HDF5, which needs a real path (it resolves the name; a memfd
// has none): those bytes go to a temporary file, the others to an anonymous in-memory one.
int buffer_file(const std::vector<std::byte>& bytes, std::string* path, std::string* temp) {
  const bool hdf5 = bytes.size() >= 19 && std::memcmp(bytes.data(), "MATLAB 7.3 MAT-file", 19) == 0;
  int fd = -1;
  if (hdf5) {
    const char* dir = std::getenv("TMPDIR");
    std::string t = std::string(dir != nullptr && *dir ? dir : "/tmp") + "/imucal-mat-XXXXXX";
    fd = ::mkstemp(t.data());
    if (fd >= 0) *temp = t;
  } else {
    fd = ::memfd_create("imucal-mat", MFD_CLOEXEC);
  }
  if (fd < 0) return -1;
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n <= 0) {
      ::close(fd);
      if (!temp->empty()) ::unlink(temp->c_str());
      return -1;
    }
    done += static_cast<std::size_t>(n);
  }
  *path = hdf5 ? *temp : "/proc/self/fd/" + std::to_string(fd);
  return fd;
}

// matio reads files, not memory: the bytes go to an anonymous in-memory file.
class MatReader final : public Reader {
 public:
  MatReader(SampleSink& sink, const ReaderOptions& o) : sink_(sink), opt_(o) {}
  void feed(std::span<const std::byte> bytes) override { buf_.insert(buf_.end(), bytes.begin(), bytes.end()); }
  void finish() override {
    std::string why;
    m_ = matio::api(&why);
    if (m_ == nullptr) return fail(why);
    std::string path, temp;
    const int fd = buffer_file(buf_, &path, &temp);
    if (fd < 0) return fail("cannot buffer the file for matio (in memory, or in $TMPDIR for a 7.3 file)");
    m_->LogInitFunc("imucal", [](int, char*) {});  // matio's own messages stay quiet
    mat_t* mat = m_->Open(path.c_str(), MAT_ACC_RDONLY);
    if (mat == nullptr) {
      ::close(fd);
      if (!temp.empty()) ::unlink(temp.c_str());
      return fail("matio cannot open this as a MATLAB file (damaged or truncated?)");
    }
    read(mat);
    m_->Close(mat);
    ::close(fd);
    if (!temp.empty()) ::unlink(temp.c_str());
  }

 private:
  void fail(const std::string& why) { sink_.on_error(why, false); }
  const matio::Api* m_ = nullptr;

  void read(mat_t* mat) {
    matvar_t* var = nullptr;
    if (!opt_.mat_variable.empty()) {
      var = m_->VarRead(mat, opt_.mat_variable.c_str());
      if (var == nullptr) return fail("no variable '" + opt_.mat_variable + "' in the file");
      if (!is_3xn(var)) {
        m_->VarFree(var);
        return fail("variable '" + opt_.mat_variable + "' is not a real 3xN, Nx3 or time-first Nx4 matrix");
      }
    } else {
      std::vector<std::string> names;
      std::string list;
      matvar_t* info = nullptr;
      while ((info = m_->VarReadNextInfo(mat)) != nullptr) {
        if (is_3xn(info)) names.emplace_back(info->name ? info->name : "");
        list += std::string(list.empty() ? "" : ", ") + (info->name ? info->name : "?");
        m_->VarFree(info);
      }
      std::string pick;
      for (const char* want : {"accraw", "magraw", "mag", "acc", "accel", "data"}) {
        for (const auto& n : names)
          if (pick.empty() && lower(n) == want) pick = n;
      }
      if (pick.empty() && names.size() == 1) pick = names[0];
      if (pick.empty()) {
        return fail(names.empty() ? "no real 3xN, Nx3 or time-first Nx4 matrix in the file (variables: " + list + ")"
                                  : "several 3xN matrices (" + list + "); name one with --var");
      }
      var = m_->VarRead(mat, pick.c_str());
      if (var == nullptr) return fail("cannot read variable '" + pick + "'");
    }
    std::string name = var->name ? var->name : "";
    SensorKind kind = SensorKind::kAccel;
    if (opt_.sensor) {
      kind = *opt_.sensor;
    } else if (lower(name).find("mag") != std::string::npos) {
      kind = SensorKind::kMag;
    } else if (lower(name).find("acc") == std::string::npos) {
      m_->VarFree(var);
      return fail("cannot tell whether '" + name + "' holds accelerometer or magnetometer data; say --sensors accel|mag");
    }
    if (var->class_type != MAT_C_DOUBLE) {
      // Convert any numeric class by reading element-wise below.
    }
    const std::size_t rows = var->dims[0], cols = var->dims[1];
    // 3×N: columns are vectors (the course's layout); N×3: rows are. 3×3: columns. With 4,
    // the first row (4×N) or column (N×4) is the time, s: [t x y z].
    const bool columns = rows == 3 || (rows == 4 && cols != 3);
    const std::size_t width = columns ? rows : cols;
    const bool timed = width == 4;
    const std::size_t n = columns ? cols : rows;
    auto at = [&](std::size_t r, std::size_t c) -> double {
      const std::size_t i = c * rows + r;  // column-major
      switch (var->class_type) {
        case MAT_C_DOUBLE: return static_cast<const double*>(var->data)[i];
        case MAT_C_SINGLE: return static_cast<const float*>(var->data)[i];
        case MAT_C_INT32: return static_cast<const std::int32_t*>(var->data)[i];
        case MAT_C_UINT32: return static_cast<const std::uint32_t*>(var->data)[i];
        case MAT_C_INT16: return static_cast<const std::int16_t*>(var->data)[i];
        case MAT_C_UINT16: return static_cast<const std::uint16_t*>(var->data)[i];
        case MAT_C_INT8: return static_cast<const std::int8_t*>(var->data)[i];
        case MAT_C_UINT8: return static_cast<const std::uint8_t*>(var->data)[i];
        default: return NAN;
      }
    };
    auto elem = [&](std::size_t k, std::size_t a) { return columns ? at(a, k) : at(k, a); };
    if (var->data == nullptr || n == 0) {
      m_->VarFree(var);
      return fail("variable '" + name + "' is empty");
    }
    if (!timed && kind == SensorKind::kAccel && n > kMaxHandPoses)
      // 10787 rows of a stream read silently as 10787 poses: say what was assumed and the way out.
      sink_.on_error(fmt::format("variable '{}' ({} x {}) has no time column: its {} vectors are taken as averaged still poses (the "
                                 "course's layout); give a recording as [t x y z], t in s (an Nx4 or 4xN matrix)",
                                 name, rows, cols, n),
                     true);
    if (timed) {
      // Time first: it must rise (else the 4 numbers are not [t x y z]).
      for (std::size_t k = 1; k < n; ++k)
        if (!(elem(k, 0) >= elem(k - 1, 0))) {
          m_->VarFree(var);
          return fail(fmt_time_error(name, k, elem(k - 1, 0), elem(k, 0)));
        }
    }
    for (std::size_t k = 0; k < n; ++k) {
      Vec3 v;
      for (std::size_t a = 0; a < 3; ++a) v(static_cast<int>(a)) = elem(k, a + (timed ? 1 : 0));
      if (!v.allFinite()) {
        sink_.on_error(name + " vector " + std::to_string(k + 1) + ": not a finite number; dropped", true);
        continue;
      }
      if (timed) {
        // A recording: samples on its own time base (accel holds are then detected).
        sink_.on_sample(Sample{static_cast<std::int64_t>(std::llround(elem(k, 0) * 1e6)), SensorId{kind, 0}, v});
      } else if (kind == SensorKind::kAccel) {
        sink_.on_feature(GivenFeature{SensorId{kind, 0}, v, 0, static_cast<std::int64_t>(k + 1)});
      } else {
        sink_.on_sample(Sample{static_cast<std::int64_t>(k), SensorId{kind, 0}, v});
      }
    }
    sink_.on_param("mat_variable_columns", static_cast<double>(n));
    m_->VarFree(var);
  }

  SampleSink& sink_;
  ReaderOptions opt_;
  std::vector<std::byte> buf_;
};

bool probe(std::span<const std::byte> head) {
  const std::string_view s(reinterpret_cast<const char*>(head.data()), std::min<std::size_t>(head.size(), 128));
  return s.rfind("MATLAB 5.0 MAT-file", 0) == 0 || s.rfind("MATLAB 7.3 MAT-file", 0) == 0;
}

std::unique_ptr<Reader> create(SampleSink& sink, const ReaderOptions& o) {
  return std::make_unique<MatReader>(sink, o);
}

}  // namespace

void register_mat(Registry& registry) {
  registry.add_reader(ReaderInfo{"mat", "MATLAB .mat, v5 or 7.3 (3xN or Nx3 matrix, or [t x y z] with t in s, via matio)", &probe, &create});
}

}  // namespace imucal
