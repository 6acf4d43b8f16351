#include "plugins/exporters/json/json.hpp"

#include <memory>

#include "imucal/result_json.hpp"
#include "imucal/calibrate.hpp"
#include "imucal/registry.hpp"

namespace imucal {
namespace {

class JsonExporter final : public Exporter {
 public:
  std::string name() const override { return "json"; }
  std::string file_extension() const override { return ".json"; }
  Expected<std::string> render(const InputResult& result, const ExportOptions&) const override {
    return to_json(result);
  }
};

}  // namespace

void register_json(Registry& registry) { registry.add_exporter(std::make_unique<JsonExporter>()); }

}  // namespace imucal
