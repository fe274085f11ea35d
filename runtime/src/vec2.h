/*
 * vec2.h - two-lane double vectors for the solvers' per-state loops.
 *
 * With GCC or Clang (their vector extension: SSE2 on x86-64, NEON on
 * arm64, plain scalar code elsewhere) a vec2 holds two states; any other
 * compiler (an FMU's sources built by the importer), or a build with
 * -DMDLC_NO_VECTOR, gets one lane and the same loops. The lanes do exactly the scalar operations, in the same
 * order, so results do not depend on the width. Arrays that the loops walk
 * are padded to a multiple of VEC2_WIDTH (vec2_padded).
 */
#ifndef MDLC_VEC2_H
#define MDLC_VEC2_H

#include <math.h>
#include <stddef.h>
#include <string.h>

#if (defined(__GNUC__) || defined(__clang__)) && !defined(MDLC_NO_VECTOR)
typedef double vec2 __attribute__((vector_size(16)));
typedef long long vec2_bits __attribute__((vector_size(16)));
#define VEC2_WIDTH 2
static inline vec2 vec2_splat(double x) { return (vec2){x, x}; }
static inline double vec2_lane(vec2 v, int l) { return v[l]; }
static inline vec2 vec2_abs(vec2 v)
{
    const vec2_bits magnitude = {0x7fffffffffffffffLL, 0x7fffffffffffffffLL};
    return (vec2)((vec2_bits)v & magnitude);
}
#else
typedef double vec2;
#define VEC2_WIDTH 1
static inline vec2 vec2_splat(double x) { return x; }
static inline double vec2_lane(vec2 v, int l) { return (void)l, v; }
static inline vec2 vec2_abs(vec2 v) { return fabs(v); }
#endif

/* unaligned loads and stores (memcpy compiles to one move) */
static inline vec2 vec2_load(const double *p)
{
    vec2 v;
    memcpy(&v, p, sizeof v);
    return v;
}

static inline void vec2_store(double *p, vec2 v) { memcpy(p, &v, sizeof v); }

/* n rounded up to a whole number of vectors */
static inline size_t vec2_padded(size_t n) { return (n + VEC2_WIDTH - 1) / VEC2_WIDTH * VEC2_WIDTH; }

#endif
