/* Pre-integrated transfer function (Engel, Kraus and Ertl 2001; issue 25):
 * the compositing loop blends segments between neighbouring lattice samples
 * instead of point samples. A segment whose value runs linearly from front u_f
 * to back u_b over one step has the opacity and (premultiplied) colour of the
 * emission-absorption integral of the transfer function over [u_f, u_b], read
 * from an n x n table over the TF's own entries, so a transfer-function
 * feature narrower than the value change of one step still shows (a point
 * sample steps over it).
 *
 * The model is the point model's, integrated: table opacity a at extinction
 * tau(a) = -ln(1 - a * density) per opacity unit, a full step's optical depth
 * = exponent * tau (exponent = step / opacity_unit), emission colour c.
 *   - Piece e (table positions e .. e + 1, the TF linear in between): its
 *     extinction integral I_e and its extinction-weighted mean colour, once
 *     per transfer function and density (tvray_preint_piece, on the host,
 *     which keeps their prefix sums: tvray_preint_sum).
 *   - Table entry (i, j), i != j: the segment crosses pieces i .. j (in that
 *     order), each for 1 / |j - i| of the step; they are composited front to
 *     back, each with opacity 1 - exp(-exponent / |j - i| * I_e). The colour's
 *     attenuation within one piece is neglected (one piece spans one table
 *     entry); the opacity is exact: 1 - exp(-sum of optical depths).
 *   - Entry (i, i): a constant segment, the point model's sample of entry i,
 *     so a homogeneous medium composites as without pre-integration.
 * The device builds the table per transfer function and step (kernels/
 * preintegrate.cl, host/render/renderer.cpp); the double reference builds it
 * with the same function (host/render/reference_renderer.cpp).
 *
 * Skipping stays lossless: entry (i, j) is non-zero only if some table entry
 * i .. j has opacity, and the bilinear lookup of (u_f, u_b) weights only
 * entries that the exact classification (tvray_classify.h) weights for some
 * value between u_f and u_b; a segment inside empty cells therefore blends
 * exactly 0 (see tvray_composite_preintegrated for the segments at the ends
 * of an interval).
 *
 * Needs TVRAY_REAL and tvray_render_math.h. No include guard, as for
 * tvray_render_math.h (one instantiation per precision). */

/* Sub-samples per piece for its integrals (midpoint rule): the TF is linear
 * within a piece, tau(a) smooth unless a * density nears 1. */
#define TVRAY_PREINT_PIECE_SAMPLES 16
/* Extinction of an opaque entry (a * density = 1): finite, so the integrals
 * stay finite; exp(-700 / 64) ~ 2e-5, so a sixty-fourth of a step of it is
 * still 99.998 % opaque. */
#define TVRAY_PREINT_MAX_EXTINCTION ((TVRAY_REAL)700)
/* The most chunks one table entry composites (tvray_preint_entry). */
#define TVRAY_PREINT_CHUNKS 64

/* Extinction per opacity unit of table opacity alpha at `density`. */
TVRAY_INLINE TVRAY_REAL tvray_extinction(TVRAY_REAL alpha, TVRAY_REAL density) {
  const TVRAY_REAL a = fmin(fmax(alpha * density, (TVRAY_REAL)0), (TVRAY_REAL)1);
  if (a >= (TVRAY_REAL)1) return TVRAY_PREINT_MAX_EXTINCTION;
  return fmin(-log1p(-a), TVRAY_PREINT_MAX_EXTINCTION);
}

/* Piece e of a table of n entries: (mean colour r, g, b, extinction integral
 * I) over table positions e .. e + 1; colour 0 where I is 0. */
TVRAY_INLINE tvray_rgba tvray_preint_piece(const TVRAY_TF_SPACE float* tf, int n, int e, TVRAY_REAL density) {
  const tvray_rgba e0 = tvray_tf_read_entry(tf, e), e1 = tvray_tf_read_entry(tf, e + 1 < n ? e + 1 : n - 1);
  TVRAY_REAL ext = (TVRAY_REAL)0, r = (TVRAY_REAL)0, g = (TVRAY_REAL)0, b = (TVRAY_REAL)0;
  for (int q = 0; q < TVRAY_PREINT_PIECE_SAMPLES; ++q) {
    const TVRAY_REAL w = ((TVRAY_REAL)q + (TVRAY_REAL)0.5) / (TVRAY_REAL)TVRAY_PREINT_PIECE_SAMPLES;
    const TVRAY_REAL tau = tvray_extinction(tvray_lerp(e0.a, e1.a, w), density);
    ext += tau;
    r += tau * tvray_lerp(e0.r, e1.r, w);
    g += tau * tvray_lerp(e0.g, e1.g, w);
    b += tau * tvray_lerp(e0.b, e1.b, w);
  }
  tvray_rgba p;
  p.a = ext / (TVRAY_REAL)TVRAY_PREINT_PIECE_SAMPLES;
  p.r = ext > (TVRAY_REAL)0 ? r / ext : (TVRAY_REAL)0;
  p.g = ext > (TVRAY_REAL)0 ? g / ext : (TVRAY_REAL)0;
  p.b = ext > (TVRAY_REAL)0 ? b / ext : (TVRAY_REAL)0;
  return p;
}

/* Sum of channel ch (0 extinction, 1..3 extinction x colour r, g, b) over
 * pieces lo .. hi - 1, from the prefix sums: per table position e, the sums
 * over pieces < e, accumulated in double on the host and stored as float
 * hi + lo parts (8 floats per position: 4 hi, 4 lo), so a difference keeps
 * double's accuracy and a run of transparent pieces sums to exactly 0. */
TVRAY_INLINE TVRAY_REAL tvray_preint_sum(const TVRAY_GLOBAL float* prefix, int lo, int hi, int ch) {
  return ((TVRAY_REAL)prefix[8 * hi + ch] - (TVRAY_REAL)prefix[8 * lo + ch]) +
         ((TVRAY_REAL)prefix[8 * hi + 4 + ch] - (TVRAY_REAL)prefix[8 * lo + 4 + ch]);
}

/* Table entry (front i, back j): premultiplied colour and opacity of a
 * segment of one step from table position i to j, over `prefix` (see
 * tvray_preint_sum). A segment across d pieces composites them in at most
 * TVRAY_PREINT_CHUNKS chunks of consecutive pieces, each chunk's extinction
 * summed and its colour extinction-weighted: piece by piece up to that many,
 * so the work per entry is bounded (a 1024-entry table is ~6.7e7 chunk
 * blends, not 3.6e8); a chunk is then at most 1/TVRAY_PREINT_CHUNKS of the
 * step and only the colour's attenuation inside it is neglected. The opacity
 * stays exact: 1 - exp(-sum of depths). */
TVRAY_INLINE tvray_rgba tvray_preint_entry(const TVRAY_TF_SPACE float* tf, const TVRAY_GLOBAL float* prefix, int i,
                                           int j, TVRAY_REAL density, TVRAY_REAL exponent) {
  tvray_rgba out;
  if (i == j) {
    const tvray_rgba c = tvray_tf_read_entry(tf, i);
    const TVRAY_REAL a = tvray_correct_opacity(c.a, density, exponent);
    out.r = c.r * a, out.g = c.g * a, out.b = c.b * a, out.a = a;
    return out;
  }
  const int d = i < j ? j - i : i - j;
  const int chunks = d < TVRAY_PREINT_CHUNKS ? d : TVRAY_PREINT_CHUNKS;
  const TVRAY_REAL share = exponent / (TVRAY_REAL)d; /* each piece's part of the step */
  TVRAY_REAL depth = (TVRAY_REAL)0, transmit = (TVRAY_REAL)1;
  out.r = out.g = out.b = (TVRAY_REAL)0;
  for (int c = 0; c < chunks; ++c) {
    const int q0 = c * d / chunks, q1 = (c + 1) * d / chunks; /* pieces q0 .. q1 - 1 from the front */
    const int lo = i < j ? i + q0 : i - q1, hi = i < j ? i + q1 : i - q0;
    const TVRAY_REAL ext = tvray_preint_sum(prefix, lo, hi, 0);
    if (!(ext > (TVRAY_REAL)0)) continue;
    /* 1 - exp(-x), with its series where 1 - exp(-x) would cancel: as
     * accurate as expm1 (relative error < x^3 / 24 < 5e-11 below 1e-3) and
     * 2.2x faster to build on PoCL (docs/quality.md). */
    const TVRAY_REAL x = share * ext;
    const TVRAY_REAL a = x > (TVRAY_REAL)1e-3 ? (TVRAY_REAL)1 - exp(-x)
                                               : x * ((TVRAY_REAL)1 - x * ((TVRAY_REAL)0.5 - x / (TVRAY_REAL)6));
    const TVRAY_REAL w = transmit * a / ext;
    out.r += w * tvray_preint_sum(prefix, lo, hi, 1);
    out.g += w * tvray_preint_sum(prefix, lo, hi, 2);
    out.b += w * tvray_preint_sum(prefix, lo, hi, 3);
    depth += share * ext;
    transmit *= (TVRAY_REAL)1 - a;
  }
  out.a = -expm1(-depth); /* 1 - product of (1 - a) would lose small opacities */
  return out;
}

/* Bilinear lookup of segment (u_front, u_back) in an n x n table (row =
 * front), positions as tvray_tf_lookup computes them, so that the entries it
 * weights are the ones the exact classification counts. */
TVRAY_INLINE tvray_rgba tvray_preint_lookup(const TVRAY_TF_SPACE float* table, int n, TVRAY_REAL u_front,
                                            TVRAY_REAL u_back) {
  const TVRAY_REAL xf = fmin(fmax(u_front, (TVRAY_REAL)0), (TVRAY_REAL)1) * (TVRAY_REAL)(n - 1);
  const TVRAY_REAL xb = fmin(fmax(u_back, (TVRAY_REAL)0), (TVRAY_REAL)1) * (TVRAY_REAL)(n - 1);
  const int i0 = (int)xf, j0 = (int)xb; /* >= 0: truncation is floor */
  const int i1 = i0 + 1 < n ? i0 + 1 : n - 1, j1 = j0 + 1 < n ? j0 + 1 : n - 1;
  const TVRAY_REAL wf = xf - (TVRAY_REAL)i0, wb = xb - (TVRAY_REAL)j0;
  const tvray_rgba e00 = tvray_tf_read_entry(table, i0 * n + j0), e01 = tvray_tf_read_entry(table, i0 * n + j1);
  const tvray_rgba e10 = tvray_tf_read_entry(table, i1 * n + j0), e11 = tvray_tf_read_entry(table, i1 * n + j1);
  tvray_rgba c;
  c.r = tvray_lerp(tvray_lerp(e00.r, e01.r, wb), tvray_lerp(e10.r, e11.r, wb), wf);
  c.g = tvray_lerp(tvray_lerp(e00.g, e01.g, wb), tvray_lerp(e10.g, e11.g, wb), wf);
  c.b = tvray_lerp(tvray_lerp(e00.b, e01.b, wb), tvray_lerp(e10.b, e11.b, wb), wf);
  c.a = tvray_lerp(tvray_lerp(e00.a, e01.a, wb), tvray_lerp(e10.a, e11.a, wb), wf);
  return c;
}
