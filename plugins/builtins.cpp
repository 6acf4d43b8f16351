// The built-in plugins, registered explicitly (no static initialisers). Each lives in
// plugins/<kind>/<name>/ and uses only the public headers (imucal/*.hpp, imucal/plugin/*.hpp),
// as an outside plugin does; the library's core names none of them.

#include "imucal/registry.hpp"
#include "plugins/exporters/ardupilot_params/ardupilot_params.hpp"
#include "plugins/exporters/json/json.hpp"
#include "plugins/exporters/px4_params/px4_params.hpp"
#include "plugins/models/diag_k/diag_k.hpp"
#include "plugins/models/ellipsoid/ellipsoid.hpp"
#include "plugins/models/gyro_misalign/gyro_misalign.hpp"
#include "plugins/models/misalign/misalign.hpp"
#include "plugins/readers/csv/csv.hpp"
#include "plugins/readers/dataflash/dataflash.hpp"
#include "plugins/readers/imutk_text/imutk_text.hpp"
#include "plugins/readers/mat/mat.hpp"
#include "plugins/readers/psp/psp.hpp"
#include "plugins/readers/tlog/tlog.hpp"
#include "plugins/readers/ulog/ulog.hpp"
#include "plugins/solvers/ceres_lm/ceres_lm.hpp"
#include "plugins/solvers/course_lm/course_lm.hpp"
#include "plugins/solvers/ellipsoid_lsq/ellipsoid_lsq.hpp"

namespace imucal {

Registry Registry::with_builtins() {
  Registry r;
  register_diag_k(r);
  register_misalign(r);
  register_ellipsoid(r);
  register_gyro_misalign(r);
  register_ceres_lm(r);
  register_ellipsoid_lsq(r);
  register_course_lm(r);
  // Readers are probed in this order; the text formats come last since they are the loosest.
  register_psp(r);
  register_ulog(r);
  register_dataflash(r);
  register_tlog(r);
  register_mat(r);
  register_csv(r);
  register_imutk_text(r);
  register_json(r);
  register_px4_params(r);
  register_ardupilot_params(r);
  return r;
}

}  // namespace imucal
