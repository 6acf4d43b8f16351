#pragma once
// Writes a real matrix into a .mat file with matio (for tests of the .mat reader).
#include <matio.h>

#include <string>
#include <vector>

namespace imucal::test {

/// `col_major` holds rows×cols doubles in MATLAB's column-major order.
inline bool write_mat(const std::string& path, const std::string& var, std::size_t rows, std::size_t cols,
                      std::vector<double> col_major, mat_ft version = MAT_FT_MAT5) {
  mat_t* m = Mat_CreateVer(path.c_str(), nullptr, version);
  if (m == nullptr) return false;
  size_t dims[2] = {rows, cols};
  matvar_t* v = Mat_VarCreate(var.c_str(), MAT_C_DOUBLE, MAT_T_DOUBLE, 2, dims, col_major.data(), 0);
  const bool ok = v != nullptr && Mat_VarWrite(m, v, MAT_COMPRESSION_NONE) == 0;
  if (v) Mat_VarFree(v);
  Mat_Close(m);
  return ok;
}

}  // namespace imucal::test
