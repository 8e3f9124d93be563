#pragma once
// The Eigen ABI of tsobs (docs/design.md §9): every translation unit that includes a tsobs header
// must compile Eigen with the alignment the libraries were compiled with, whatever its -march.
//
// Eigen otherwise derives its alignment from the vector unit it compiles for. With AVX-512
// (-march=native on such a CPU) a MatrixXd's heap block comes from Eigen's own aligned malloc
// (64 bytes, the block's address offset from malloc's); for generic x86-64 straight from malloc.
// A matrix allocated on one side and freed or resized on the other then corrupts the heap
// ("double free or corruption"), and fixed-size objects differ in alignment and size. The
// tsobs::eigen_abi CMake target (linked by tsobs::model, so by every tsobs target) defines
//   EIGEN_MAX_ALIGN_BYTES=64         every build: the same aligned malloc, the widest x86-64 vector
//   EIGEN_MAX_STATIC_ALIGN_BYTES=16  fixed-size objects laid out as in a generic build
// on the compiler's command line, before any Eigen header. This header refuses to compile with
// anything else, so a mismatch is a compile error instead of heap corruption at run time.
// Without CMake: add -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16 to every file
// that shares Eigen objects with tsobs.

#include <Eigen/Core>

#define TSOBS_EIGEN_MAX_ALIGN_BYTES 64
#define TSOBS_EIGEN_MAX_STATIC_ALIGN_BYTES 16

#if EIGEN_MAX_ALIGN_BYTES != TSOBS_EIGEN_MAX_ALIGN_BYTES || EIGEN_DEFAULT_ALIGN_BYTES != TSOBS_EIGEN_MAX_ALIGN_BYTES
#error "tsobs: Eigen's heap alignment differs from the tsobs libraries': compile with -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16 (a tsobs:: CMake target adds them; docs/design.md section 9)"
#endif
#if EIGEN_MAX_STATIC_ALIGN_BYTES != TSOBS_EIGEN_MAX_STATIC_ALIGN_BYTES
#error "tsobs: Eigen's fixed-size alignment differs from the tsobs libraries': compile with -DEIGEN_MAX_ALIGN_BYTES=64 -DEIGEN_MAX_STATIC_ALIGN_BYTES=16 (a tsobs:: CMake target adds them; docs/design.md section 9)"
#endif
#if EIGEN_MALLOC_ALREADY_ALIGNED
#error "tsobs: EIGEN_MALLOC_ALREADY_ALIGNED is set: the tsobs libraries allocate Eigen's heap blocks with Eigen's own aligned malloc (docs/design.md section 9)"
#endif
