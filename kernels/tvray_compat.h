/* Lets one header compile as OpenCL C, C and C++ (as NanoVDB's CNanoVDB.h does).
 * Shared headers use only these names for qualifiers and fixed-width types. */
#ifndef TVRAY_COMPAT_H
#define TVRAY_COMPAT_H

#ifdef __OPENCL_VERSION__
typedef uint tvray_u32;
typedef int tvray_i32;
typedef ushort tvray_u16;
typedef uchar tvray_u8;
/* -DTVRAY_FORCE_INLINE (the host sets it for GPUs, and for the render kernels
 * on CPUs): shared functions take
 * the ray state by pointer; inlined, it stays in registers instead of a
 * per-work-item stack frame. -DTVRAY_NO_FORCE_INLINE (in TVRAY_BUILD_OPTIONS)
 * turns it off for measuring. */
#if defined(TVRAY_FORCE_INLINE) && !defined(TVRAY_NO_FORCE_INLINE)
#define TVRAY_INLINE inline __attribute__((always_inline))
#else
#define TVRAY_INLINE inline
#endif
#define TVRAY_GLOBAL __global
#define TVRAY_CONSTANT __constant
#define TVRAY_PRIVATE __private
#define TVRAY_LOCAL __local
/* Fully unrolls a loop of constant trip count: a rolled batch loop keeps
 * its array in per-work-item memory and its reads one after another
 * (tvray_composite_loop.h). */
#define TVRAY_UNROLL _Pragma("unroll")
#else
#include <stdint.h>
#include <math.h>
typedef uint32_t tvray_u32;
typedef int32_t tvray_i32;
typedef uint16_t tvray_u16;
typedef uint8_t tvray_u8;
#define TVRAY_INLINE static inline
#define TVRAY_GLOBAL
#define TVRAY_CONSTANT
#define TVRAY_PRIVATE
#define TVRAY_LOCAL
#define TVRAY_UNROLL
#endif

/* Address space of the transfer-function table: __constant by default (thesis:
 * constant memory); -DTVRAY_TF_SPACE=__global lets a device be measured with
 * it in global memory, where divergent lookups need not serialise. */
#ifndef TVRAY_TF_SPACE
#define TVRAY_TF_SPACE TVRAY_CONSTANT
#endif

#endif /* TVRAY_COMPAT_H */
