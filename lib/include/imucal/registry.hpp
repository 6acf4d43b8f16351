#pragma once
/// @file registry.hpp
/// Plugins by name. An object handed around, never a singleton.

#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "imucal/expected.hpp"
#include "imucal/exporter.hpp"
#include "imucal/export.hpp"
#include "imucal/reader.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/solver.hpp"

namespace imucal {

class IMUCAL_EXPORT Registry {
 public:
  Registry();
  ~Registry();
  Registry(Registry&&) noexcept;
  Registry& operator=(Registry&&) noexcept;

  /// A registry holding every built-in plugin (explicit register_<name>() calls).
  static Registry with_builtins();

  void add_model(std::unique_ptr<SensorModel> model);
  void add_solver(std::unique_ptr<Solver> solver);
  void add_reader(ReaderInfo reader);
  void add_exporter(std::unique_ptr<Exporter> exporter);

  /// Lookup by name; the error lists the known names.
  Expected<const SensorModel*> model(std::string_view name) const;
  Expected<const Solver*> solver(std::string_view name) const;
  Expected<const ReaderInfo*> reader(std::string_view name) const;
  Expected<const Exporter*> exporter(std::string_view name) const;

  std::vector<std::string> model_names() const;
  std::vector<std::string> solver_names() const;
  std::vector<std::string> reader_names() const;
  std::vector<std::string> exporter_names() const;
  std::vector<const SensorModel*> models() const;
  std::vector<const Solver*> solvers() const;

  /// Loads a plugin module (plugin_abi.h) and lets it register; refuses an ABI mismatch with
  /// a message naming both versions. The module stays loaded for the process's lifetime.
  Expected<void> load_plugin(const std::string& path);
  /// Loads every module named by $IMUCAL_PLUGIN_PATH (':'-separated files or folders of .so).
  Expected<void> load_plugins_from_env();

  /// The reader whose probe accepts these first bytes; the error says what was seen.
  Expected<const ReaderInfo*> detect(std::span<const std::byte> head) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace imucal
