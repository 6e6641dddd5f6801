#pragma once
// The one error type of train/ (design rule 5: exceptions here, caught once in main and printed as
// one line), and the bridge from the Result types of src/ and infer/.

#include "core/result.h"

#include <stdexcept>
#include <string>
#include <utility>

namespace decouple::train {

/// A failure of training the user can act on; what() is the one-line message.
struct TrainError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

/// Throws TrainError with `status`'s message when it failed.
inline void throw_if_error(const Status& status) {
  if (!status.ok()) throw TrainError(status.message());
}

/// The value of `result`, or a TrainError with its message.
template <typename T>
T value_or_throw(Result<T> result) {
  if (!result.ok()) throw TrainError(result.message());
  return std::move(result).value();
}

}  // namespace decouple::train
