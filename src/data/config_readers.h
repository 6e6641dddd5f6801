#pragma once
// The `data:` section of an experiment config after reading: its globs resolved against its root.
// (The data structs' settings tables, DataConfig::visit and the rest, are defined in
// config_readers.cpp; read_settings in config/config_reader.h reads them.)

#include "config/config_reader.h"
#include "data/dataset.h"
#include "features/feature_settings.h"

#include <string>

namespace decouple {

/// Resolves a `data:` section that read_settings (config/config_reader.h) read as written, once the config has no unknown keys
/// (ConfigMap::finish): `data.root` (default: the config file's folder; a relative root is relative to that folder),
/// `${VAR}` and `${VAR:-default}` from the environment, and every set's globs into sorted files
/// without duplicates. A pattern that matches no file, or a set with no clips, is an error naming
/// its key and line.
Status resolve_data_config(ConfigMap data, DataConfig& config);

/// "${A:-b}/c" with the environment applied.
std::string expand_variables(const std::string& text);

}  // namespace decouple
