#pragma once
// The `features:` and `data:` sections of an experiment config (keys documented in
// configs/README.md, declared in FeatureSettings::visit and DataConfig::visit).

#include "config/config_reader.h"
#include "data/dataset.h"
#include "features/feature_settings.h"

#include <string>

namespace decouple {

/// Reads `features:` (all keys optional; defaults in FeatureSettings). Errors go to the map
/// (ConfigMap::finish); cross-checks are FeatureSettings::validate().
FeatureSettings read_feature_settings(ConfigMap features);

/// Reads `data:` as written (clip globs unexpanded); errors go to the map (ConfigMap::finish).
DataConfig read_data_config(ConfigMap data);

/// Resolves what read_data_config read, once the config has no unknown keys (ConfigMap::finish):
/// `data.root` (default: the config file's folder; a relative root is relative to that folder),
/// `${VAR}` and `${VAR:-default}` from the environment, and every set's globs into sorted files
/// without duplicates. A pattern that matches no file, or a set with no clips, is an error naming
/// its key and line.
Status resolve_data_config(ConfigMap data, DataConfig& config);

/// "${A:-b}/c" with the environment applied.
std::string expand_variables(const std::string& text);

}  // namespace decouple
