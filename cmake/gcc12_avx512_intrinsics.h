// Included first in every translation unit of a GCC 12 build for a CPU with AVX-512 (see
// CMakeLists.txt). GCC 12 warns "'__Y' is used uninitialized" and "may be used uninitialized"
// inside its own intrinsic headers wherever Eigen's AVX-512 code is inlined: the headers initialise
// undefined vectors from themselves (`__m512d __Y = __Y;`) on purpose (GCC bug 105593, fixed in GCC
// 13). A diagnostic pragma holds for the source lines between push and pop, so including the headers
// here mutes those two warnings for their lines only; every warning in the project's own code stays
// on.
#pragma once
#pragma GCC diagnostic push
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"
#pragma GCC diagnostic ignored "-Wuninitialized"
#include <immintrin.h>
#pragma GCC diagnostic pop
