#pragma once
// The `features:` and `data:` sections of an experiment config (keys documented in
// configs/README.md).

#include "config/config_reader.h"
#include "data/dataset.h"
#include "features/feature_settings.h"

#include <string>

namespace decouple {

/// Reads `features:` (all keys optional; defaults in FeatureSettings). Range errors are reported
/// through the map (ConfigMap::finish) and by the returned Status of validate().
FeatureSettings read_feature_settings(ConfigMap features);

/// Reads `data:`. Globs are expanded now: relative ones against `data.root` (default: the config
/// file's folder); `${VAR}` and `${VAR:-default}` expand from the environment. A pattern that
/// matches no file is an error naming its key and line.
Result<DataConfig> read_data_config(ConfigMap data);

/// Marks the top-level sections of an experiment config (data, features, network, stages, run,
/// export) as known on `root`, so a command that reads only some of them still accepts a full
/// config; what is inside the sections it does not read is checked by the commands that read them.
/// Any other top-level key stays an unknown-key error.
void accept_experiment_sections(ConfigMap& root);

/// "${A:-b}/c" with the environment applied.
std::string expand_variables(const std::string& text);

}  // namespace decouple
