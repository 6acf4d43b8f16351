/* The same ground station through the C API (imucal/imucal.h): feed a recorded tlog to a
 * session, print the snapshot struct every second of log time, then the result JSON and the
 * PX4 parameter file.   ground_station_c RECORDING.tlog */
#include <imucal/imucal.h>

#include <stdio.h>
#include <stdlib.h>

int main(int argc, char** argv) {
  if (argc != 2) {
    fprintf(stderr, "usage: ground_station_c RECORDING.tlog\n");
    return 2;
  }
  FILE* f = fopen(argv[1], "rb");
  if (!f) {
    fprintf(stderr, "ground_station_c: cannot open %s\n", argv[1]);
    return 1;
  }
  fseek(f, 0, SEEK_END);
  long size = ftell(f);
  fseek(f, 0, SEEK_SET);
  unsigned char* log = malloc((size_t)size);
  if (!log || fread(log, 1, (size_t)size, f) != (size_t)size) return 1;
  fclose(f);

  imucal_session_options o;
  imucal_session_options_init(&o);
  o.talk = 0; /* replaying a recording */
  imucal_session* s = NULL;
  char* error = NULL;
  if (imucal_session_new(&o, &s, &error) != IMUCAL_OK) {
    fprintf(stderr, "ground_station_c: %s\n", error);
    imucal_string_free(error);
    return 1;
  }
  long long next_print = 0;
  size_t pos = 0, n = (size_t)size;
  while (pos + 10 <= n) {
    long long t = 0;
    for (int k = 0; k < 8; ++k) t = (t << 8) | log[pos + (size_t)k];
    size_t frame = 1;
    if (log[pos + 8] == 0xFD) frame = 12 + log[pos + 9] + ((log[pos + 10] & 1) ? 13 : 0);
    if (log[pos + 8] == 0xFE) frame = 8 + log[pos + 9];
    if (frame > n - pos - 8) frame = n - pos - 8;
    imucal_session_feed(s, log + pos + 8, frame, t);
    size_t out_n = 0;
    (void)imucal_session_poll(s, t, &out_n);
    pos += 8 + frame;
    if (t >= next_print) {
      imucal_snapshot snap;
      imucal_session_snapshot(s, &snap);
      int poses = 0;
      for (int i = 0; i < 10; ++i) poses += (snap.poses_done_mask >> i) & 1u;
      printf("phase %d poses %d/10 points %zu gaps %.1f %% accel rms %.4g -> %.4g\n", snap.phase, poses, snap.accel_points,
             snap.mag_gaps_pct, snap.accel_rms_before, snap.accel_rms_after);
      next_print = t + 1000000;
    }
  }
  free(log);
  char* json = imucal_session_finish_json(s);
  printf("%s\n", json);
  imucal_string_free(json);
  char* params = NULL;
  int rc = imucal_session_export(s, "px4", &params, &error);
  if (rc == IMUCAL_OK) {
    printf("%s", params);
    imucal_string_free(params);
  } else {
    fprintf(stderr, "ground_station_c: %s\n", error);
    imucal_string_free(error);
  }
  imucal_session_free(s);
  return rc;
}
