/* The Gaussian motor code's search (decoder.py, `decode_gaussian`) for float32 codes, one code at
 * a time in C.
 *
 * For each code x (5 values) the nearest of the K grid points G(v_k) is found as `full_search`
 * finds it, bit for bit: three searches, every 20th point, then every 4th point near the best of
 * those, then every point of what is left open, each with the exclusion bound of `decode_gaussian`
 * (its constants come from Python: `bounds`). The first two searches may sum in any order (the
 * bound allows for it); the last one and the parabola use the distances of `grid_distances`, in
 * its order, each product and sum rounded once in float32. The kit compiles this file with
 * -ffp-contract=off (no product and sum fused into one rounding) and without -ffast-math (nothing
 * reordered), so the same bits come out on any CPU.
 *
 * snnpb_decode(n, x, gt, g2, v, bounds, out, left): codes x (n, 5); the grid's G transposed
 * gt (5, K), |G|^2 g2 (K,) and v (K,); bounds: `decoder._decode_bounds()`; out (n,) the decoded
 * values; left (n,) set to 1 for the codes this search does not take (not finite, or distances
 * that overflow: Python runs `full_search` on those). Returns how many were left.
 */
#include <float.h>
#include <math.h>

/* K (DECODE_GRID: grid points on [-1, 1]), COARSE (DECODE_STRIDE: the first search reads every
   20th point) and MID (MID_STRIDE: the second every 4th) come from the kit's build (-D) */
#if !defined(K) || !defined(COARSE) || !defined(MID) || (K - 1) % COARSE || COARSE % MID
#error "compile with -DK=2001 -DCOARSE=20 -DMID=4 (decoder.py's DECODE_GRID, DECODE_STRIDE, MID_STRIDE)"
#endif
#define NC ((K - 1) / COARSE + 1)
#define NM ((K - 1) / MID + 1)

/* grid_distances' entry (i, p): ((((x0 G0 + x1 G1) + x2 G2) + x3 G3) + x4 G4) (-2) + |G|^2 */
static inline float exact_distance(const float *x, const float *gt, const float *g2, int p) {
    float acc = x[0] * gt[p];
    acc = acc + x[1] * gt[K + p];
    acc = acc + x[2] * gt[2 * K + p];
    acc = acc + x[3] * gt[3 * K + p];
    acc = acc + x[4] * gt[4 * K + p];
    acc = acc * -2.0f;
    return acc + g2[p];
}

/* a float's bits as an integer of the same order (-0 below +0; NaN outside [-inf, inf]), so that
   the compiler can take a minimum and a maximum of many in vector instructions */
static inline int order_key(float a) {
    union {
        float f;
        int i;
    } u = {a};
    return u.i ^ ((u.i >> 31) & 0x7fffffff);
}

static inline float from_key(int i) {
    union {
        int i;
        float f;
    } u = {i ^ ((i >> 31) & 0x7fffffff)};
    return u.f;
}

/* distances (summed in an order the bound allows) at points from .. to - 1 of a table t (6, m):
   rows 0-4 the components of G, row 5 |G|^2. Returns the smallest; NaN or inf where any is not finite */
static inline float table_distances(const float *x, const float *t, int m, int from, int to, float *d) {
    int lo = order_key(INFINITY), hi = order_key(-INFINITY);
    for (int j = from; j < to; j++) {
        float dot = (((x[0] * t[j] + x[1] * t[m + j]) + x[2] * t[2 * m + j]) + x[3] * t[3 * m + j]) + x[4] * t[4 * m + j];
        d[j] = t[5 * m + j] - 2.0f * dot;
        int key = order_key(d[j]);
        lo = key < lo ? key : lo;
        hi = key > hi ? key : hi;
    }
    return isfinite(from_key(hi)) ? from_key(lo) : from_key(hi);
}

/* decoder._threshold: a point searched every `steps` grid points whose distance is above it rules
   out both intervals beside it */
static float threshold(float best, double l1, int steps, const double *bounds) {
    double err = 8.0 * ((double)FLT_EPSILON / 2) * (bounds[1] + 8.0 * bounds[0] * l1);
    double h = steps * 2.0 / (K - 1) * (1 + 1e-9);
    double slack = (bounds[3] + 2.0 * bounds[2] * l1) * h * h / 8.0;
    double thr = ((double)best + slack + 4.0 * err) * (1 + 1e-12) + 1e-300;
    return nextafterf((float)thr, INFINITY);
}

/* the first and last of d[from .. to - 1] at or below thr (last < first: none) */
static inline void open_span(const float *d, int from, int to, float thr, int *first, int *last) {
    int f = to, l = from - 1;
    for (int j = from; j < to; j++) {
        int open = d[j] <= thr;
        int a = open ? j : to, b = open ? j : from - 1;
        f = a < f ? a : f;
        l = b > l ? b : l;
    }
    *first = f;
    *last = l;
}

static inline int clamp(int i, int lo, int hi) { return i < lo ? lo : (i > hi ? hi : i); }

static inline float clip1(float a) { return a < -1.0f ? -1.0f : (a > 1.0f ? 1.0f : a); }

/* one code: 1 and *out where it is decoded, 0 where full_search must take it */
static int decode_one(const float *x, const float *gt, const float *g2, const float *v, const double *bounds,
                      const float *coarse, const float *mid, float *out) {
    double l1 = (((fabs((double)x[0]) + fabs((double)x[1])) + fabs((double)x[2])) + fabs((double)x[3])) +
                fabs((double)x[4]);
    l1 *= 1 + 1e-5; /* |g|_1, rounded up */
    if (!isfinite(l1)) return 0;
    float d[K];
    int first, last;
    /* 1. every COARSE-th grid point; the intervals beside the open ones stay open */
    float best = table_distances(x, coarse, NC, 0, NC, d);
    if (!isfinite(best)) return 0;
    open_span(d, 0, NC, threshold(best, l1, COARSE, bounds), &first, &last);
    if (last < first) return 0;
    int lo = clamp(COARSE * (first - 1), 0, K - 1), hi = clamp(COARSE * (last + 1), 0, K - 1);
    /* 2. every MID-th grid point of those intervals (lo and hi are such points) */
    best = table_distances(x, mid, NM, lo / MID, hi / MID + 1, d);
    if (!isfinite(best)) return 0;
    open_span(d, lo / MID, hi / MID + 1, threshold(best, l1, MID, bounds), &first, &last);
    if (last < first) return 0;
    lo = clamp(MID * (first - 1), lo, hi);
    hi = clamp(MID * (last + 1), lo, hi);
    /* 3. every grid point left open, in grid_distances' arithmetic; the first on ties */
    for (int p = lo; p <= hi; p++) d[p] = exact_distance(x, gt, g2, p);
    int k = lo;
    for (int p = lo + 1; p <= hi; p++) k = d[p] < d[k] ? p : k;
    /* decoder.pick: the parabola through the nearest interior point and its neighbours */
    k = clamp(k, 1, K - 2);
    float d_lo = exact_distance(x, gt, g2, k - 1), d_mid = exact_distance(x, gt, g2, k),
          d_hi = exact_distance(x, gt, g2, k + 1);
    if (!(isfinite(d_lo) && isfinite(d_mid) && isfinite(d_hi))) return 0;
    float curv = (d_lo - 2.0f * d_mid) + d_hi, shift = 0.0f;
    if (curv > 0) shift = clip1((0.5f * (d_lo - d_hi)) / curv);
    *out = clip1(v[k] + shift * (float)(2.0 / (K - 1)));
    return 1;
}

long snnpb_decode(long n, const float *x, const float *gt, const float *g2, const float *v, const double *bounds,
                  float *out, unsigned char *left) {
    float coarse[6 * NC], mid[6 * NM]; /* every COARSE-th and every MID-th grid point, by row */
    for (int r = 0; r < 6; r++) {
        const float *row = r < 5 ? gt + r * K : g2;
        for (int c = 0; c < NC; c++) coarse[r * NC + c] = row[c * COARSE];
        for (int j = 0; j < NM; j++) mid[r * NM + j] = row[j * MID];
    }
    long missed = 0;
    for (long i = 0; i < n; i++) {
        left[i] = !decode_one(x + 5 * i, gt, g2, v, bounds, coarse, mid, out + i);
        missed += left[i];
    }
    return missed;
}

/* The sizes this library was compiled for: K, COARSE, MID (the kit checks them). */
void snnpb_decode_sizes(int *sizes) {
    sizes[0] = K;
    sizes[1] = COARSE;
    sizes[2] = MID;
}
