// imucal-wmm-convert: NOAA's WMM.COF → GeographicLib's NAME.wmm + NAME.wmm.cof.
#include <cstdio>
#include <fstream>
#include <sstream>
#include <string>

#include "imucal/field_model.hpp"
#include "imucal/input.hpp"

int main(int argc, char** argv) {
  if (argc < 3 || std::string(argv[1]) == "--help") {
    std::fprintf(stderr,
                 "usage: imucal-wmm-convert WMM.COF OUTDIR [NAME]\n"
                 "Converts NOAA's World Magnetic Model coefficients into GeographicLib's format\n"
                 "(OUTDIR/NAME.wmm and OUTDIR/NAME.wmm.cof; NAME defaults to wmm2025).\n");
    return argc < 3 ? 2 : 0;
  }
  const std::string in = argv[1], dir = argv[2], name = argc > 3 ? argv[3] : "wmm2025";
  std::ifstream f(in, std::ios::binary);
  if (!f) {
    std::fprintf(stderr, "imucal-wmm-convert: %s: cannot open\n", in.c_str());
    return 1;
  }
  std::ostringstream ss;
  ss << f.rdbuf();
  std::string wmm, cof;
  if (auto r = imucal::convert_wmm_cof(ss.str(), name, &wmm, &cof); !r) {
    std::fprintf(stderr, "imucal-wmm-convert: %s: %s\n", in.c_str(), r.error().message.c_str());
    return 1;
  }
  for (const auto& [path, text] : {std::pair{dir + "/" + name + ".wmm", wmm}, std::pair{dir + "/" + name + ".wmm.cof", cof}}) {
    if (auto w = imucal::write_file_atomic(path, text); !w) {
      std::fprintf(stderr, "imucal-wmm-convert: %s\n", w.error().message.c_str());
      return 1;
    }
  }
  std::fprintf(stderr, "imucal-wmm-convert: wrote %s/%s.wmm and .wmm.cof (%zu bytes)\n", dir.c_str(), name.c_str(), cof.size());
  return 0;
}
