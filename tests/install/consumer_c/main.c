/* A C host built out of tree against an installed imucal: the C API end to end. */
#include <imucal/imucal.h>

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

int main(void) {
  /* Ten course-like poses of a sensor with scale 1.01/0.99/1.02 and offsets 0.1/-0.2/0.3. */
  const double dirs[10][3] = {{0, 0, -1}, {0, 0, 1}, {0, 1, 0}, {0, -1, 0}, {-1, 0, 0},
                              {1, 0, 0}, {0, .7071068, -.7071068}, {0, -.7071068, -.7071068},
                              {-.7071068, 0, -.7071068}, {.7071068, 0, -.7071068}};
  const double k[3] = {1.01, 0.99, 1.02}, b[3] = {0.1, -0.2, 0.3};
  double xyz[30];
  for (int i = 0; i < 10; ++i)
    for (int a = 0; a < 3; ++a) xyz[3 * i + a] = 9.80665 * dirs[i][a] / k[a] - b[a];
  imucal_result* r = NULL;
  char* err = NULL;
  int st = imucal_calibrate_accel_points(xyz, 10, 0, NULL, &r, &err);
  if (st != 0) {
    fprintf(stderr, "failed (%s): %s\n", imucal_status_string(st), err);
    imucal_string_free(err);
    return 1;
  }
  double M[9], bb[3];
  imucal_result_affine(r, M, bb);
  char* json = imucal_result_json(r);
  printf("imucal %s (C): K = %.6f %.6f %.6f, b = %.6f %.6f %.6f, %zu bytes of JSON\n", imucal_version_string(), M[0], M[4],
         M[8], bb[0], bb[1], bb[2], json ? strlen(json) : (size_t)0);
  imucal_string_free(json);
  imucal_result_free(r);
  int ok = fabs(M[0] - k[0]) < 1e-6 && fabs(M[4] - k[1]) < 1e-6 && fabs(bb[2] - b[2]) < 1e-6;
  /* Too few points: a clear error, not a crash. */
  st = imucal_calibrate_accel_points(xyz, 3, 0, NULL, &r, &err);
  ok = ok && st == 5 && err != NULL;
  imucal_string_free(err);
  imucal_field f;
  ok = ok && imucal_expected_field(80, 0, 0, 2025.0, &f, NULL) == 0 && fabs(f.Z_nT - 54791.5) < 0.1;
  return ok ? 0 : 1;
}
