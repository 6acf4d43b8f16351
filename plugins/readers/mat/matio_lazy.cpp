#include "plugins/readers/mat/matio_lazy.hpp"

#include <dlfcn.h>

#include <mutex>

#ifndef IMUCAL_MATIO_SONAME
#define IMUCAL_MATIO_SONAME "libmatio.so"
#endif

namespace imucal::matio {

namespace {

template <class F>
bool bind(void* lib, const char* name, F* out) {
  void* p = ::dlsym(lib, name);
  *out = reinterpret_cast<F>(p);
  return p != nullptr;
}

}  // namespace

const Api* api(std::string* why) {
  static Api a;
  static std::string error;
  static std::once_flag once;
  std::call_once(once, [] {
    void* lib = ::dlopen(IMUCAL_MATIO_SONAME, RTLD_NOW | RTLD_LOCAL);
    if (lib == nullptr) {
      const char* e = ::dlerror();
      error = std::string("cannot load " IMUCAL_MATIO_SONAME " (matio, needed for .mat files): ") + (e ? e : "unknown error");
      return;
    }
    Api b;
    const bool ok = bind(lib, "Mat_LogInitFunc", &b.LogInitFunc) && bind(lib, "Mat_Open", &b.Open) &&
                    bind(lib, "Mat_Close", &b.Close) && bind(lib, "Mat_VarRead", &b.VarRead) &&
                    bind(lib, "Mat_VarReadNextInfo", &b.VarReadNextInfo) && bind(lib, "Mat_VarFree", &b.VarFree);
    if (!ok) {
      error = IMUCAL_MATIO_SONAME " lacks a function imucal needs (an incompatible matio?)";
      return;
    }
    a = b;
  });
  if (a.Open == nullptr) {
    if (why) *why = error;
    return nullptr;
  }
  return &a;
}

}  // namespace imucal::matio
