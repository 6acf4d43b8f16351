#pragma once
/// @file json.hpp
/// Exporter `json`: the result document of docs/json-schema.md.
namespace imucal {
class Registry;
void register_json(Registry& registry);
}  // namespace imucal
