/* The plugin entry point. A plugin is a shared module compiled against an installed imucal; it
 * exports these two C functions. imucal calls imucal_plugin_abi() first and refuses a plugin
 * built for another ABI (the C++ objects a plugin hands over need the same compiler and imucal
 * version), then imucal_plugin_register(), which adds its models, solvers, readers or exporters
 * to the registry (an imucal::Registry behind the opaque pointer). */
#ifndef IMUCAL_PLUGIN_ABI_H
#define IMUCAL_PLUGIN_ABI_H

#include <stdint.h>

/* 2: SampleSink::on_temperature and on_baro (thermal compensation). */
/* 3: SampleSink::on_attitude and on_current (flight calibration of the compass). */
/* 4: SampleSink::on_throttle, AttitudeSample::source (the log's attitude estimates apart). */
/* 5: StreamChecks::admit and StreamSummary::add inline (a plugin built before calls symbols that are gone). */
#define IMUCAL_PLUGIN_ABI_VERSION 5u

#ifdef __cplusplus
extern "C" {
#endif

typedef struct imucal_registry imucal_registry;

/* Returns the IMUCAL_PLUGIN_ABI_VERSION the plugin was compiled with. */
typedef uint32_t (*imucal_plugin_abi_fn)(void);
/* Registers the plugin's contents; returns 0 on success. `abi` is the host's version. */
typedef int (*imucal_plugin_register_fn)(imucal_registry* registry, uint32_t abi);

#ifdef __cplusplus
}
#endif

#endif /* IMUCAL_PLUGIN_ABI_H */
