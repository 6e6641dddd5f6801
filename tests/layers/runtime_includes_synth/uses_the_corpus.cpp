// Fixture for the layers.refuse-include test: the runtime including the synthetic corpus, which
// cmake/layers.cmake must refuse (this file is never compiled).
#include "runtime/decoupler.h"
#include "synth/corpus.h"
