#pragma once
/// @file imucal.hpp
/// Umbrella header: the whole public C++ API of libimucal.
#include "imucal/calibrate.hpp"
#include "imucal/calibration.hpp"
#include "imucal/expected.hpp"
#include "imucal/exporter.hpp"
#include "imucal/feature_point.hpp"
#include "imucal/firmware_params.hpp"
#include "imucal/input.hpp"
#include "imucal/orientation.hpp"
#include "imucal/reader.hpp"
#include "imucal/registry.hpp"
#include "imucal/sample_sink.hpp"
#include "imucal/sensor_model.hpp"
#include "imucal/solver.hpp"
#include "imucal/static_detector.hpp"
#include "imucal/types.hpp"
