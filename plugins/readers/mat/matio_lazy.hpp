#pragma once
// matio, loaded when the first .mat file is read rather than when the program starts: linked
// in, it pulled in HDF5, curl, GnuTLS, Kerberos and LDAP (35 libraries, ~5.5 ms of every
// imucal-batch start, whatever the input), and only the .mat reader needs it.
#include <matio.h>

#include <string>

namespace imucal::matio {

struct Api {
  int (*LogInitFunc)(const char*, void (*)(int, char*)) = nullptr;
  mat_t* (*Open)(const char*, int) = nullptr;
  int (*Close)(mat_t*) = nullptr;
  matvar_t* (*VarRead)(mat_t*, const char*) = nullptr;
  matvar_t* (*VarReadNextInfo)(mat_t*) = nullptr;
  void (*VarFree)(matvar_t*) = nullptr;
};

/// The library's functions (loaded once, thread-safe), or null with the reason in `why`.
const Api* api(std::string* why);

}  // namespace imucal::matio
