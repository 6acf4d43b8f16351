#include "imucal/registry.hpp"

#include <dlfcn.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <sstream>

#include "imucal/plugin_abi.h"


namespace imucal {

Exporter::~Exporter() = default;
Reader::~Reader() = default;

struct Registry::Impl {
  std::vector<std::unique_ptr<SensorModel>> models;
  std::vector<std::unique_ptr<Solver>> solvers;
  std::vector<ReaderInfo> readers;
  std::vector<std::unique_ptr<Exporter>> exporters;
};

Registry::Registry() : impl_(std::make_unique<Impl>()) {}
Registry::~Registry() = default;
Registry::Registry(Registry&&) noexcept = default;
Registry& Registry::operator=(Registry&&) noexcept = default;

void Registry::add_model(std::unique_ptr<SensorModel> m) { impl_->models.push_back(std::move(m)); }
void Registry::add_solver(std::unique_ptr<Solver> s) { impl_->solvers.push_back(std::move(s)); }
void Registry::add_reader(ReaderInfo r) { impl_->readers.push_back(std::move(r)); }
void Registry::add_exporter(std::unique_ptr<Exporter> e) { impl_->exporters.push_back(std::move(e)); }

namespace {

std::string join(const std::vector<std::string>& v) {
  std::string out;
  for (const auto& s : v) out += (out.empty() ? "" : ", ") + s;
  return out;
}

}  // namespace

Expected<const SensorModel*> Registry::model(std::string_view name) const {
  for (const auto& m : impl_->models)
    if (m->name() == name) return static_cast<const SensorModel*>(m.get());
  return make_error(ErrorCode::kNotFound,
                    "unknown model '" + std::string(name) + "' (known: " + join(model_names()) + ")");
}

Expected<const Solver*> Registry::solver(std::string_view name) const {
  for (const auto& s : impl_->solvers)
    if (s->name() == name) return static_cast<const Solver*>(s.get());
  return make_error(ErrorCode::kNotFound,
                    "unknown solver '" + std::string(name) + "' (known: " + join(solver_names()) + ")");
}

Expected<const ReaderInfo*> Registry::reader(std::string_view name) const {
  for (const auto& r : impl_->readers)
    if (r.name == name) return &r;
  return make_error(ErrorCode::kNotFound,
                    "unknown format '" + std::string(name) + "' (known: " + join(reader_names()) + ")");
}

Expected<const Exporter*> Registry::exporter(std::string_view name) const {
  for (const auto& e : impl_->exporters)
    if (e->name() == name) return static_cast<const Exporter*>(e.get());
  return make_error(ErrorCode::kNotFound, "unknown exporter '" + std::string(name) +
                                              "' (known: " + join(exporter_names()) + ")");
}

std::vector<std::string> Registry::model_names() const {
  std::vector<std::string> v;
  for (const auto& m : impl_->models) v.push_back(m->name());
  return v;
}
std::vector<std::string> Registry::solver_names() const {
  std::vector<std::string> v;
  for (const auto& s : impl_->solvers) v.push_back(s->name());
  return v;
}
std::vector<std::string> Registry::reader_names() const {
  std::vector<std::string> v;
  for (const auto& r : impl_->readers) v.push_back(r.name);
  return v;
}
std::vector<std::string> Registry::exporter_names() const {
  std::vector<std::string> v;
  for (const auto& e : impl_->exporters) v.push_back(e->name());
  return v;
}
std::vector<const SensorModel*> Registry::models() const {
  std::vector<const SensorModel*> v;
  for (const auto& m : impl_->models) v.push_back(m.get());
  return v;
}
std::vector<const Solver*> Registry::solvers() const {
  std::vector<const Solver*> v;
  for (const auto& s : impl_->solvers) v.push_back(s.get());
  return v;
}

Expected<const ReaderInfo*> Registry::detect(std::span<const std::byte> head) const {
  if (head.empty()) return make_error(ErrorCode::kFormat, "the file is empty");
  for (const auto& r : impl_->readers) {
    if (r.probe && r.probe(head)) return &r;
  }
  // Say what was seen, printable bytes only.
  std::string seen;
  for (std::size_t i = 0; i < std::min<std::size_t>(head.size(), 16); ++i) {
    const auto c = static_cast<unsigned char>(head[i]);
    seen += (c >= 32 && c < 127) ? static_cast<char>(c) : '.';
  }
  return make_error(ErrorCode::kFormat, "unrecognised format (starts with \"" + seen +
                                            "\"); known formats: " + join(reader_names()));
}

}  // namespace imucal

namespace imucal {

Expected<void> Registry::load_plugin(const std::string& path) {
  void* h = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);
  if (h == nullptr) {
    const char* e = ::dlerror();
    return make_error(ErrorCode::kIo, "plugin " + path + ": cannot load: " + (e ? e : "unknown error"));
  }
  auto abi = reinterpret_cast<imucal_plugin_abi_fn>(::dlsym(h, "imucal_plugin_abi"));
  auto reg = reinterpret_cast<imucal_plugin_register_fn>(::dlsym(h, "imucal_plugin_register"));
  if (abi == nullptr || reg == nullptr) {
    ::dlclose(h);
    return make_error(ErrorCode::kFormat, "plugin " + path + ": not an imucal plugin (no imucal_plugin_abi / imucal_plugin_register)");
  }
  const std::uint32_t theirs = abi();
  if (theirs != IMUCAL_PLUGIN_ABI_VERSION) {
    ::dlclose(h);
    return make_error(ErrorCode::kUnsupported, "plugin " + path + " was built for plugin ABI " + std::to_string(theirs) +
                                                   ", this imucal " + std::string(IMUCAL_VERSION_STRING) + " has ABI " +
                                                   std::to_string(IMUCAL_PLUGIN_ABI_VERSION) +
                                                   ": rebuild the plugin against this imucal");
  }
  if (const int rc = reg(reinterpret_cast<imucal_registry*>(this), IMUCAL_PLUGIN_ABI_VERSION); rc != 0) {
    return make_error(ErrorCode::kInvalidArgument, "plugin " + path + ": its register function failed (" + std::to_string(rc) + ")");
  }
  return {};
}

Expected<void> Registry::load_plugins_from_env() {
  const char* env = std::getenv("IMUCAL_PLUGIN_PATH");
  if (env == nullptr || *env == 0) return {};
  std::stringstream ss(env);
  std::string item;
  while (std::getline(ss, item, ':')) {
    if (item.empty()) continue;
    std::error_code ec;
    if (std::filesystem::is_directory(item, ec)) {
      for (const auto& e : std::filesystem::directory_iterator(item, ec)) {
        if (e.path().extension() == ".so")
          if (auto r = load_plugin(e.path().string()); !r) return r;
      }
    } else if (auto r = load_plugin(item); !r) {
      return r;
    }
  }
  return {};
}

}  // namespace imucal
