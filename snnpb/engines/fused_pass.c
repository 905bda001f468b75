/* The fused engine's pass (snnpb/fused.py): E and its per-block partial gradients, Eq. (7)-(12),
   for every block of the training data, in one compiled loop. What snnpb/engine.py does with a
   dozen library calls per pass of blocks is done here chunk by chunk (S = 64 samples), so that a
   chunk's activations and errors stay in the first-level cache and tanh, tanh' and the mask are
   applied to the products while they are still in registers:

     forward   H = tanh(w_H<-VI [1; VI]), VR = tanh(w_VR<-H [1; H])              Eq. (7)
               r = (sC [1; VR] - MO_hat) * mask                                  Eq. (8), (12)
     backward  d_VR = sC[:, 1:]^T r * (1 - VR^2),  d_H = w_VR<-H[:, 1:]^T d_VR * (1 - H^2)
     partials  d_H [1; VI]^T,  d_VR [1; H]^T,  r [1; VR]^T,  sum r^2   (without the factor 2 scale)

   Zeros skipped: the retina of an empty sector is 0, so in a vector of L samples many rows of
   [1; VI] are 0 in every sample. m (one 64-bit word per sample vector, snnpb_row_bits) marks the
   rows that are not; H sums over those alone, and the gradient of w_H<-VI leaves out the vectors
   of its lanes past the last of them; the vectors of padding alone at the end of a block (m = 0)
   are left out whole. What is left out would add exact zeros, so no sum changes (the sign of a
   zero aside), and the order of what is added stays the one described below.
   snnpb/fused.py orders the rows and samples so that more is left out (fused.sparse_order).

   Layout: the engine's own arrays (BlockedGradients), feature-major per block of C samples
   (C a multiple of L):
     m (P * C / L)  x (P, NX, C)  t (P, NMO, C)  mask (P, 1, C)  sc (P, NMO, NVR+1)  sct (P, NVR, NMO)
     partials g_h_vi (P, NH, NX)  g_vr_h (P, NVR, NH+1)  g_sc (P, NMO, NVR+1)  e (P)
   Sizes are compile-time macros: NX = 1 + N_VI, NH, NVR, NMO (snnpb/fused.py compiles one library
   per set of sizes).

   Summation order, fixed by the data alone (never by threads or timings): the gradients of the
   weights into the hidden and visual layers add the samples of a block one after another, in
   sample order (vector lanes hold the columns of the result: x and d_VR are transposed in
   registers); dE/dsC and E add each lane's samples in order, then the lanes. Blocks are
   independent, so which thread takes which block (they share them out as they go, so that a
   thread slowed by other work takes fewer) changes no bit; the sums over the blocks then add
   them in block order, from 0, whichever thread adds which element. The threads are the
   library's own (POSIX threads, at the end of this file).

   Portable C with the vector extensions of GCC and Clang (tested with GCC 11 and 12 and Clang 22).
   The vector width L and the register tiles follow the machine it is compiled for (-march=native):
   16 floats and 32 registers with AVX-512, 8 and 16 with AVX/AVX2, 4 and 32 on 64-bit ARM (NEON),
   4 and 16 otherwise (SSE2); L changes the order of the lane sums, as any other CPU does. */
#if defined(__AVX512F__)
#include <immintrin.h>
#define L 16                                   /* samples per vector */
#define NREG 32                                /* vector registers */
#elif defined(__AVX__)
#include <immintrin.h>
#define L 8
#define NREG 16
#elif defined(__aarch64__)
#define L 4
#define NREG 32
#else
#define L 4
#define NREG 16
#endif
#define S 64                                   /* samples per chunk */
#if NX > 64
#error "[1; VI] of more than 64 rows: the rows with a non-zero are kept in 64 bits (rowbits)"
#endif
#define TS (NREG == 32 ? 4 : 2)                /* sample vectors of a layer's register tile */
#define TI (NREG == 32 ? 4 : 6)                /* rows of a layer's register tile (6 with 16 registers: faster with AVX2) */
#define NHB (NH + 1)                           /* [1; H] */
#define NVRB (NVR + 1)                         /* [1; VR] */
#define KV ((NX + L - 1) / L)                  /* vectors of a transposed [1; VI] sample */
#define JV ((NVR + L - 1) / L)                 /* vectors of a transposed d_VR sample */
#define ACC (NREG - 6)                         /* accumulators a gradient pass keeps in registers */
#define MIN(a, b) ((a) < (b) ? (a) : (b))
#define MAX(a, b) ((a) > (b) ? (a) : (b))
#define IB MIN(NH, MAX(1, ACC / KV))           /* rows of dE/dw_H<-VI per pass */
#define QB MIN(NHB, MAX(1, ACC / JV))          /* rows of (dE/dw_VR<-H)^T per pass */
#define WMAX MAX(KV, JV)                       /* the wider of the two transposed rows */
#define AMAX MAX(ACC, MAX(IB * KV, QB * JV))  /* the accumulators of a gradient pass (at most ACC, but a row at least) */

typedef float v __attribute__((vector_size(L * 4)));
typedef int vi __attribute__((vector_size(L * 4)));
typedef float vu __attribute__((vector_size(L * 4), aligned(4), may_alias));  /* unaligned access */
#define INL static inline __attribute__((always_inline))
#define NOINL static __attribute__((noinline))
#define UNROLL _Pragma("GCC unroll 32")

INL v load(const float *p) { return *(const vu *)p; }
INL void store(float *p, v a) { *(vu *)p = a; }
INL v splat(float a) { return (v){} + a; }

/* tanh to float precision: x P(x^2) / Q(x^2), a [9/8] rational fitted to tanh on [0, 7.905] for
   the least largest relative error (benchmarks/fit_tanh.py makes the coefficients), clamped where
   the fit ends. Compiled here it is at most 4.8 units in the last place of float32 from tanh (5.3
   without fused multiply-adds), as close as the [13/6] rational of the Eigen library that it
   replaced, with one vector operation fewer. NaN in, NaN out, so a diverged network shows as a
   non-finite E (tests/test_fused.py checks both through snnpb_tanh) */
INL v vtanh(v x) {
  const float clamp = 7.90531110763549805f;
#if L == 16 && defined(__AVX512F__)  /* min/max return their second operand when one is NaN: x, so NaN stays NaN */
  x = (v)_mm512_min_ps(_mm512_set1_ps(clamp), _mm512_max_ps(_mm512_set1_ps(-clamp), (__m512)x));
#elif L == 8 && defined(__AVX__)
  x = (v)_mm256_min_ps(_mm256_set1_ps(clamp), _mm256_max_ps(_mm256_set1_ps(-clamp), (__m256)x));
#else  /* comparisons with NaN are false: NaN stays NaN */
  vi hi = x > clamp, lo = x < -clamp;
  x = (v)(((vi)x & ~(hi | lo)) | ((vi)splat(clamp) & hi) | ((vi)splat(-clamp) & lo));
#endif
  v x2 = x * x;
  v p = x2 * 1.541760497048017e-08f + 2.2016534785507247e-05f;
  p = x2 * p + 0.00357860722579062f;
  p = x2 * p + 0.13450302183628082f;
  p = x2 * p + 1.0f;
  p = x * p;
  v q = x2 * 8.594786322646542e-07f + 0.00034230065648443997f;
  q = x2 * q + 0.02619079314172268f;
  q = x2 * q + 0.46783629059791565f;
  q = x2 * q + 1.0f;
  return p / q;
}

/* L x L transpose in registers, r[i][l] -> r[l][i]: log2(L) butterfly stages of two-vector shuffles */
#if L == 16
#define LO1 0, 16, 2, 18, 4, 20, 6, 22, 8, 24, 10, 26, 12, 28, 14, 30
#define HI1 1, 17, 3, 19, 5, 21, 7, 23, 9, 25, 11, 27, 13, 29, 15, 31
#define LO2 0, 1, 16, 17, 4, 5, 20, 21, 8, 9, 24, 25, 12, 13, 28, 29
#define HI2 2, 3, 18, 19, 6, 7, 22, 23, 10, 11, 26, 27, 14, 15, 30, 31
#define LO4 0, 1, 2, 3, 16, 17, 18, 19, 8, 9, 10, 11, 24, 25, 26, 27
#define HI4 4, 5, 6, 7, 20, 21, 22, 23, 12, 13, 14, 15, 28, 29, 30, 31
#define LO8 0, 1, 2, 3, 4, 5, 6, 7, 16, 17, 18, 19, 20, 21, 22, 23
#define HI8 8, 9, 10, 11, 12, 13, 14, 15, 24, 25, 26, 27, 28, 29, 30, 31
#elif L == 8
#define LO1 0, 8, 2, 10, 4, 12, 6, 14
#define HI1 1, 9, 3, 11, 5, 13, 7, 15
#define LO2 0, 1, 8, 9, 4, 5, 12, 13
#define HI2 2, 3, 10, 11, 6, 7, 14, 15
#define LO4 0, 1, 2, 3, 8, 9, 10, 11
#define HI4 4, 5, 6, 7, 12, 13, 14, 15
#else
#define LO1 0, 4, 2, 6
#define HI1 1, 5, 3, 7
#define LO2 0, 1, 4, 5
#define HI2 2, 3, 6, 7
#endif
#if defined(__clang__)  /* a two-vector shuffle: indices into the concatenation of a and b */
#define SHUFFLE(a, b, ...) __builtin_shufflevector(a, b, __VA_ARGS__)
#else  /* GCC (every version with vector extensions; __builtin_shufflevector only from GCC 12) */
#define SHUFFLE(a, b, ...) __builtin_shuffle(a, b, (vi){__VA_ARGS__})
#endif
#define STAGE(b) UNROLL for (int i = 0; i < L; i++) if (!(i & b)) { v a = r[i], c = r[i | b]; \
    r[i] = SHUFFLE(a, c, LO##b); r[i | b] = SHUFFLE(a, c, HI##b); }
INL void transpose(v r[L]) {
  STAGE(1) STAGE(2)
#if L >= 8
  STAGE(4)
#endif
#if L >= 16
  STAGE(8)
#endif
}

/* rows L rb .. L rb + L - 1 (zero from row n on) of an (n, ld) array, L samples from p, stored
   transposed: sample l at out[l * ldo + L rb ...] */
INL void transpose_rows(const float *p, int ld, int n, int rb, float *out, int ldo) {
  v r[L];
  UNROLL for (int i = 0; i < L; i++) r[i] = (L * rb + i < n) ? load(p + (long)(L * rb + i) * ld) : (v){};
  transpose(r);
  UNROLL for (int l = 0; l < L; l++) store(out + (long)l * ldo + L * rb, r[l]);
}

/* what a layer does to its products before they are stored */
enum { TANH, TANH_GRAD, RESIDUAL };

/* n rows x ns sample vectors of out = epi(w x), w (n, K) with row stride ldw, x (K, ns L):
   TANH tanh(a); TANH_GRAD a (1 - y^2) with y = aux; RESIDUAL (a - aux) mask, and e += out^2.
   The TANH and RESIDUAL layers read [1; input]: their products start from the bias weights
   (w[:, 0] * 1, exactly) instead of multiplying row 0. The padding samples of the first layer,
   whose row 0 is 0, so get tanh(bias) instead of tanh(0); the mask zeroes all they feed. */
INL void rows(int n, int ns, int epi, int K, const float *w, int ldw, const float *x, int ldx,
              float *out, int ldo, const float *aux, int lda, const float *mask, v *e) {
  v acc[TI][TS];
  int k0 = epi != TANH_GRAD;  /* the first row of x that is not the bias unit */
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < ns; b++) acc[a][b] = k0 ? splat(w[a * ldw]) : (v){};
  for (int k = k0; k < K; k++) {
    v xk[TS];
    UNROLL for (int b = 0; b < ns; b++) xk[b] = load(x + (long)k * ldx + b * L);
    UNROLL for (int a = 0; a < n; a++) {
      float wk = w[a * ldw + k];
      UNROLL for (int b = 0; b < ns; b++) acc[a][b] += xk[b] * wk;
    }
  }
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < ns; b++) {
    v y = acc[a][b];
    if (epi == TANH) y = vtanh(y);
    else if (epi == TANH_GRAD) { v t = load(aux + (long)a * lda + b * L); y = y * (1.f - t * t); }
    else { y = (y - load(aux + (long)a * lda + b * L)) * load(mask + b * L); e[b] += y * y; }
    store(out + (long)a * ldo + b * L, y);
  }
}

INL void layer_ns(int ns, int epi, int M, int K, const float *w, int ldw, const float *x, int ldx,
                  float *out, int ldo, const float *aux, int lda, const float *mask, v *e) {
  int i = 0;
  for (; i + TI <= M; i += TI)
    rows(TI, ns, epi, K, w + i * ldw, ldw, x, ldx, out + (long)i * ldo, ldo, aux ? aux + (long)i * lda : 0, lda, mask, e);
  if (M % TI)
    rows(M % TI, ns, epi, K, w + i * ldw, ldw, x, ldx, out + (long)i * ldo, ldo, aux ? aux + (long)i * lda : 0, lda, mask, e);
}

/* M rows of out = epi(w x) for the nv sample vectors of one chunk, TS vectors at a time (the
   tile's width a constant in each call); e: the lane sums of the residuals' squares (TS vectors) */
INL void layer(int nv, int epi, int M, int K, const float *w, int ldw, const float *x, int ldx,
               float *out, int ldo, const float *aux, int lda, const float *mask, v *e) {
  int b = 0;
  for (; b + TS <= nv; b += TS)
    layer_ns(TS, epi, M, K, w, ldw, x + b * L, ldx, out + b * L, ldo, aux ? aux + b * L : 0, lda, mask ? mask + b * L : 0, e);
  for (; b < nv; b++)
    layer_ns(1, epi, M, K, w, ldw, x + b * L, ldx, out + b * L, ldo, aux ? aux + b * L : 0, lda, mask ? mask + b * L : 0, e);
}

/* H = tanh(w_H<-VI [1; VI]) one sample vector at a time, over the rows of [1; VI] that are not 0
   in all its L samples (bit k of m: row k has a non-zero; the rows skipped would add exact zeros),
   in ascending order as rows() adds them: the retina of an empty sector is 0, and in a vector of
   samples with few objects in view most rows are. THR rows of H per register tile. */
#define THR MIN(NH, NREG - 4)
typedef unsigned long long rowbits;

INL void h_rows(int n, int nk, const int *ks, const float *w, const float *x, int ldx, float *out) {
  v acc[THR];
  UNROLL for (int a = 0; a < n; a++) acc[a] = splat(w[a * NX]);
  for (int j = 0; j < nk; j++) {
    int k = ks[j];
    v xk = load(x + (long)k * ldx);
    UNROLL for (int a = 0; a < n; a++) acc[a] += xk * w[a * NX + k];
  }
  UNROLL for (int a = 0; a < n; a++) store(out + (long)a * S, acc[a]);
}

/* tanh in place on n vectors p[0], p[stride], ..., 8 at a time (independent chains) */
INL void tanh_vectors(int n, float *p, long stride) {
  int a = 0;
  for (; a + 8 <= n; a += 8) {
    v y[8];
    UNROLL for (int j = 0; j < 8; j++) y[j] = vtanh(load(p + (a + j) * stride));
    UNROLL for (int j = 0; j < 8; j++) store(p + (a + j) * stride, y[j]);
  }
  for (; a < n; a++) store(p + a * stride, vtanh(load(p + a * stride)));
}

NOINL void h_layer(int nv, const rowbits *m, const float *w, const float *x, int ldx, float *out) {
  for (int g = 0; g < nv; g++) {
    int ks[NX], nk = 0;
    for (rowbits b = m[g] & ~1ULL; b; b &= b - 1) ks[nk++] = __builtin_ctzll(b);  /* row 0, the bias unit, starts the sums */
    int i = 0;
    for (; i + THR <= NH; i += THR) h_rows(THR, nk, ks, w + i * NX, x + g * L, ldx, out + (long)i * S + g * L);
    if (NH % THR) h_rows(NH % THR, nk, ks, w + i * NX, x + g * L, ldx, out + (long)i * S + g * L);
  }
  for (int i = 0; i < NH; i++) tanh_vectors(nv, out + (long)i * S, L);
}

/* forward and backward of one chunk (nv sample vectors): hb (NHB, S), vrb (NVRB, S) with their bias rows set,
   r (NMO, S), d_vr (NVR, S), d_h (NH, S); x, t, mask point at the chunk (row stride C) */
NOINL void forward_backward(int nv, const rowbits *m, const float *x, int C, const float *t, const float *mask, const float *sc,
                            const float *sct, const float *w1, const float *w2, const float *w2t,
                            float *hb, float *vrb, float *r, float *d_vr, float *d_h, v *e) {
  h_layer(nv, m, w1, x, C, hb + S);                                            /* H */
  layer(nv, TANH, NVR, NHB, w2, NHB, hb, S, vrb + S, S, 0, 0, 0, 0);           /* VR */
  layer(nv, RESIDUAL, NMO, NVRB, sc, NVRB, vrb, S, r, S, t, C, mask, e);       /* r */
  layer(nv, TANH_GRAD, NVR, NMO, sct, NMO, r, S, d_vr, S, vrb + S, S, 0, 0);   /* d_VR */
  layer(nv, TANH_GRAD, NH, NVR, w2t, NVR, d_vr, S, d_h, S, hb + S, S, 0, 0);   /* d_H */
}

/* vectors of a transposed [1; VI] sample that the gradient reads for a sample vector with non-zero
   rows m: up to the last that holds one (the rest are 0 in all L samples, and add exact zeros);
   1, 2, 3 or all KV, the widths grad_h_vi is compiled for; 0 for padding alone */
INL int x_vectors(rowbits m) {
  int w = m ? (64 - __builtin_clzll(m) + L - 1) / L : 0;
  return w > 3 ? KV : w;
}

/* the chunk's [1; VI] (its first wx[g] of KV vectors a sample) and d_VR (JV vectors a sample), sample-major */
NOINL void transposes(int nv, const int *wx, const float *x, int C, const float *d_vr, float *xT, float *dvrT) {
  for (int g = 0; g < nv; g++) {
    UNROLL for (int rb = 0; rb < KV; rb++) if (rb < wx[g]) transpose_rows(x + g * L, C, NX, rb, xT + (long)g * L * KV * L, KV * L);
    UNROLL for (int rb = 0; rb < JV; rb++) transpose_rows(d_vr + g * L, S, NVR, rb, dvrT + (long)g * L * JV * L, JV * L);
  }
}

/* rows r0 .. r0 + n of acc_rows (WS vectors a row; lanes: columns of the result), their first W
   vectors, += the outer products of samples s0 .. s1 - 1 of the chunk, one sample after another:
   scalars (rows, S) times T (sample-major, WS vectors a sample, the first W read) */
INL void outer_rows(int n, int W, int WS, int r0, int s0, int s1, const float *scalars, const float *T, v *acc_rows) {
  v acc[AMAX];
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int c = 0; c < W; c++) acc[a * W + c] = acc_rows[(r0 + a) * WS + c];
  for (int s = s0; s < s1; s++) {
    v t[WMAX];
    UNROLL for (int c = 0; c < W; c++) t[c] = load(T + (long)s * WS * L + c * L);
    UNROLL for (int a = 0; a < n; a++) {
      float d = scalars[(long)(r0 + a) * S + s];
      UNROLL for (int c = 0; c < W; c++) acc[a * W + c] += t[c] * d;
    }
  }
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int c = 0; c < W; c++) acc_rows[(r0 + a) * WS + c] = acc[a * W + c];
}

/* all M rows of acc_rows, P rows (P W accumulators in registers) at a time */
INL void outer(int M, int P, int W, int WS, int s0, int s1, const float *scalars, const float *T, v *acc_rows) {
  int r = 0;
  for (; r + P <= M; r += P) outer_rows(P, W, WS, r, s0, s1, scalars, T, acc_rows);
  if (M % P) outer_rows(M % P, W, WS, r, s0, s1, scalars, T, acc_rows);
}

/* acc1 (NH, KV vectors; lanes: columns of dE/dw_H<-VI) += d_H [1; VI]^T, each run of sample vectors
   with the same wx (x_vectors) through that many vectors of the transposed [1; VI] alone */
#define IBW(W) MIN(NH, MAX(1, ACC / (W)))    /* rows of dE/dw_H<-VI per pass, W vectors a row */
NOINL void grad_h_vi(int nv, const int *wx, const float *d_h, const float *xT, v *acc1) {
  for (int g0 = 0, g1; g0 < nv; g0 = g1) {
    for (g1 = g0 + 1; g1 < nv && wx[g1] == wx[g0]; g1++) {}
    int s0 = g0 * L, s1 = g1 * L;
    switch (wx[g0]) {
      case 0: break;  /* padding: d_H is 0 */
#if KV > 1
      case 1: outer(NH, IBW(1), 1, KV, s0, s1, d_h, xT, acc1); break;
#endif
#if KV > 2
      case 2: outer(NH, IBW(2), 2, KV, s0, s1, d_h, xT, acc1); break;
#endif
#if KV > 3
      case 3: outer(NH, IBW(3), 3, KV, s0, s1, d_h, xT, acc1); break;
#endif
      default: outer(NH, IB, KV, KV, s0, s1, d_h, xT, acc1);
    }
  }
}

/* acc2 (NHB, JV vectors; lanes: rows of dE/dw_VR<-H) += [1; H] d_VR^T */
NOINL void grad_vr_h(int samples, const float *hb, const float *dvrT, v *acc2) { outer(NHB, QB, JV, JV, 0, samples, hb, dvrT, acc2); }

/* rows o0 .. o0 + n of acc3 (NMO, NVRB; lanes: samples) += r [1; VR]^T */
INL void g3_rows(int n, int ns, int o0, const float *r, const float *vrb, v *acc3) {
  v rr[4][TS];
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < ns; b++) rr[a][b] = load(r + (long)(o0 + a) * S + b * L);
  for (int m = 0; m < NVRB; m++) {
    v vb[TS];
    UNROLL for (int b = 0; b < ns; b++) vb[b] = load(vrb + (long)m * S + b * L);
    UNROLL for (int a = 0; a < n; a++) {
      v acc = acc3[(o0 + a) * NVRB + m];
      UNROLL for (int b = 0; b < ns; b++) acc += rr[a][b] * vb[b];
      acc3[(o0 + a) * NVRB + m] = acc;
    }
  }
}
INL void g3_ns(int ns, const float *r, const float *vrb, v *acc3) {
  int o = 0;
  for (; o + 4 <= NMO; o += 4) g3_rows(4, ns, o, r, vrb, acc3);
  for (; o < NMO; o++) g3_rows(1, ns, o, r, vrb, acc3);
}
NOINL void grad_sc(int nv, const float *r, const float *vrb, v *acc3) {
  int b = 0;
  for (; b + TS <= nv; b += TS) g3_ns(TS, r + b * L, vrb + b * L, acc3);
  for (; b < nv; b++) g3_ns(1, r + b * L, vrb + b * L, acc3);
}

INL float lane_sum(v a) {
  float sum = 0.f;
  for (int l = 0; l < L; l++) sum += a[l];
  return sum;
}

/* one block of C samples; scratch: snnpb_scratch_floats() floats of this caller's own */
static void block(int C, const rowbits *m, const float *x, const float *t, const float *mask, const float *sc, const float *sct,
                  const float *w1, const float *w2, const float *w2t, float *scratch,
                  float *g_h_vi, float *g_vr_h, float *g_sc, float *e) {
  float *hb = scratch, *vrb = hb + NHB * S, *r = vrb + NVRB * S, *d_vr = r + NMO * S, *d_h = d_vr + NVR * S;
  float *xT = d_h + NH * S, *dvrT = xT + S * KV * L;
  v acc1[NH * KV], acc2[NHB * JV], acc3[NMO * NVRB], e_lanes[TS];
  for (int i = 0; i < NH * KV; i++) acc1[i] = (v){};
  for (int i = 0; i < NHB * JV; i++) acc2[i] = (v){};
  for (int i = 0; i < NMO * NVRB; i++) acc3[i] = (v){};
  for (int b = 0; b < TS; b++) e_lanes[b] = (v){};
  for (int b = 0; b < S / L; b++) { store(hb + b * L, splat(1.f)); store(vrb + b * L, splat(1.f)); }  /* bias rows */
  int Cw = C;  /* up to the last sample vector with a sample: the padding after it would add exact zeros */
  while (Cw > 0 && !m[Cw / L - 1]) Cw -= L;
  for (int s0 = 0; s0 < Cw; s0 += S) {
    int nv = MIN(S, Cw - s0) / L;  /* sample vectors of this chunk */
    const rowbits *mc = m + s0 / L;
    int wx[S / L];
    for (int g = 0; g < nv; g++) wx[g] = x_vectors(mc[g]);
    forward_backward(nv, mc, x + s0, C, t + s0, mask + s0, sc, sct, w1, w2, w2t, hb, vrb, r, d_vr, d_h, e_lanes);
    transposes(nv, wx, x + s0, C, d_vr, xT, dvrT);
    grad_h_vi(nv, wx, d_h, xT, acc1);
    grad_vr_h(nv * L, hb, dvrT, acc2);
    grad_sc(nv, r, vrb, acc3);
  }
  for (int i = 0; i < NH; i++) for (int k = 0; k < NX; k++) g_h_vi[i * NX + k] = acc1[i * KV + k / L][k % L];
  for (int j = 0; j < NVR; j++) for (int q = 0; q < NHB; q++) g_vr_h[j * NHB + q] = acc2[q * JV + j / L][j % L];
  for (int o = 0; o < NMO; o++) for (int m = 0; m < NVRB; m++) g_sc[o * NVRB + m] = lane_sum(acc3[o * NVRB + m]);
  v lanes = e_lanes[0];
  for (int b = 1; b < TS; b++) lanes += e_lanes[b];
  *e = lane_sum(lanes);
}

/* the partials of blocks *next .. n_blocks - 1, each taken by whichever thread asks first
   (*next is shared by every thread of one pass and counted up atomically; a block's partials
   depend on the block alone, so who takes it changes no bit); C (samples per block) a multiple
   of L */
static void pass_blocks(int *next, int n_blocks, int C, const rowbits *m, const float *x, const float *t, const float *mask, const float *sc,
                        const float *sct, const float *w1, const float *w2, const float *w2t, float *scratch,
                        float *g_h_vi, float *g_vr_h, float *g_sc, float *e) {
  for (int b = __atomic_fetch_add(next, 1, __ATOMIC_RELAXED); b < n_blocks; b = __atomic_fetch_add(next, 1, __ATOMIC_RELAXED))
    block(C, m + (long)b * (C / L), x + (long)b * NX * C, t + (long)b * NMO * C, mask + (long)b * C, sc + (long)b * NMO * NVRB,
          sct + (long)b * NVR * NMO, w1, w2, w2t, scratch,
          g_h_vi + (long)b * NH * NX, g_vr_h + (long)b * NVR * NHB, g_sc + (long)b * NMO * NVRB, e + b);
}

/* ---- the threads of a pass: the caller and up to MAXT - 1 workers that live as long as the
   process and sleep between passes (a condition variable: no CPU time while idle). Python's own
   thread pool cost more per pass (a future, and a wake-up through the interpreter lock each way). ---- */
#include <pthread.h>
#include <sched.h>
#include <time.h>
#if defined(__x86_64__) || defined(__i386__)
#define RELAX() __builtin_ia32_pause()
#elif defined(__aarch64__)
#define RELAX() __asm__ __volatile__("yield")
#else
#define RELAX() ((void)0)
#endif
#define MAXT 64
#define SPIN_NS 200000L                        /* how long a thread polls for the others (last blocks, acknowledgements) before it yields */

static struct {
  int threads, n_blocks, C, next, threads_done, n_concepts;
  const rowbits *m;
  const int *concept;
  const float *x, *t, *mask, *sc, *sct, *w1, *w2, *w2t;
  float *scratch, *g_h_vi, *g_vr_h, *g_sc, *e, *sum_h_vi, *sum_vr_h, *sum_sc;
  long n_scratch;
} job;                                         /* the pass now running */
static int generation, acknowledged, started;  /* passes begun; workers done with this one; workers running */
static pthread_mutex_t lock = PTHREAD_MUTEX_INITIALIZER, one_pass = PTHREAD_MUTEX_INITIALIZER;
static pthread_cond_t wake = PTHREAD_COND_INITIALIZER;

static long now_ns(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return ts.tv_sec * 1000000000L + ts.tv_nsec;
}

static void wait_until(int *counter, int value) {  /* poll, and after SPIN_NS yield the CPU between polls */
  long t0 = now_ns();
  for (int i = 1; __atomic_load_n(counter, __ATOMIC_ACQUIRE) < value; i++) {
    RELAX();
    if (i % 64 == 0 && now_ns() - t0 > SPIN_NS) sched_yield();
  }
}

/* out[i] = the sum of p[b * stride + i] over the blocks b < n_blocks, in block order, i in lo .. hi - 1 */
static void block_sums(const float *p, int n_blocks, long stride, long lo, long hi, float *out) {
  for (long i = lo; i < hi; i++) out[i] = 0.f;
  for (int b = 0; b < n_blocks; b++)
    for (long i = lo; i < hi; i++) out[i] += p[b * stride + i];
}

/* thread k of the pass: blocks while any is left; then, once every thread is done with its
   blocks, its share of the block sums of dE/dw_H<-VI and dE/dw_VR<-H (thread 0 also those of
   dE/dsC, per concept). Each sum is one thread's, in block order, whatever the share. */
static void thread_blocks(int k) {
  pass_blocks(&job.next, job.n_blocks, job.C, job.m, job.x, job.t, job.mask, job.sc, job.sct, job.w1, job.w2, job.w2t,
              job.scratch + (long)k * job.n_scratch, job.g_h_vi, job.g_vr_h, job.g_sc, job.e);
  __atomic_fetch_add(&job.threads_done, 1, __ATOMIC_RELEASE);
  wait_until(&job.threads_done, job.threads);
  const long n1 = (long)NH * NX, n2 = (long)NVR * NHB;
  long lo = (n1 + n2) * k / job.threads, hi = (n1 + n2) * (k + 1) / job.threads;
  if (lo < n1) block_sums(job.g_h_vi, job.n_blocks, n1, lo, MIN(hi, n1), job.sum_h_vi);
  if (hi > n1) block_sums(job.g_vr_h, job.n_blocks, n2, MAX(lo, n1) - n1, hi - n1, job.sum_vr_h);
  if (k == 0) {
    for (long i = 0; i < (long)job.n_concepts * NMO * NVRB; i++) job.sum_sc[i] = 0.f;
    for (int b = 0; b < job.n_blocks; b++)
      for (int i = 0; i < NMO * NVRB; i++) job.sum_sc[(long)job.concept[b] * NMO * NVRB + i] += job.g_sc[(long)b * NMO * NVRB + i];
  }
}

static void *worker(void *arg) {  /* arg: its index k + MAXT x the passes begun before it started */
  int k = (int)((long)arg % MAXT), seen = (int)((long)arg / MAXT);
  for (;;) {
    pthread_mutex_lock(&lock);
    while (generation == seen) pthread_cond_wait(&wake, &lock);
    pthread_mutex_unlock(&lock);
    seen++;  /* every worker acknowledges every pass before the next begins, so none is skipped */
    if (k < job.threads) thread_blocks(k);
    __atomic_fetch_add(&acknowledged, 1, __ATOMIC_RELEASE);
  }
  return 0;
}

static void after_fork_in_child(void) {  /* the workers do not survive a fork: start afresh */
  started = acknowledged = generation = 0;
  pthread_mutex_init(&lock, 0);
  pthread_mutex_init(&one_pass, 0);
  pthread_cond_init(&wake, 0);
}

static int start_workers(int wanted) {  /* workers running after trying to have `wanted` */
  static int fork_handler;
  if (!fork_handler) fork_handler = !pthread_atfork(0, 0, after_fork_in_child);
  while (started < wanted && started < MAXT - 1) {
    pthread_t th;
    pthread_attr_t attr;
    pthread_attr_init(&attr);
    pthread_attr_setdetachstate(&attr, PTHREAD_CREATE_DETACHED);
    int failed = pthread_create(&th, &attr, worker, (void *)((long)generation * MAXT + started + 1));
    pthread_attr_destroy(&attr);
    if (failed) break;  /* fewer threads: the same bits, later */
    started++;
  }
  return started;
}

/* ---- the library's interface (snnpb/fused.py) ---- */

/* m[g], g < n_vectors: the rows of [1; VI] (bit k: row k) with a non-zero in sample vector g of x
   (P, NX, C), the vectors in the order of the layout (C / L of each block); snnpb_pass reads them */
void snnpb_row_bits(long n_vectors, int C, const float *x, rowbits *m) {
  for (long g = 0; g < n_vectors; g++) {
    long b = g / (C / L), off = (g % (C / L)) * L;
    rowbits bits = 0;
    for (int k = 0; k < NX; k++)
      for (int l = 0; l < L; l++)
        if (x[(b * NX + k) * C + off + l] != 0.f) { bits |= 1ULL << k; break; }
    m[g] = bits;
  }
}

/* sizes the library was compiled for: NX, NH, NVR, NMO, L */
void snnpb_sizes(int *out) { out[0] = NX; out[1] = NH; out[2] = NVR; out[3] = NMO; out[4] = L; }

/* out[i] = the pass's tanh of in[i], i < n (n a multiple of L): for the tests */
void snnpb_tanh(int n, const float *in, float *out) {
  for (int i = 0; i + L <= n; i += L) store(out + i, vtanh(load(in + i)));
}

/* floats of scratch one thread of snnpb_pass needs */
long snnpb_scratch_floats(void) { return (long)(NHB + NVRB + NMO + NVR + NH) * S + (long)S * (KV + JV) * L; }

/* the partials of all n_blocks blocks and their sums (sum_h_vi (NH, NX), sum_vr_h (NVR, NHB), and
   sum_sc (n_concepts, NMO, NVRB) over the blocks of each concept, concept[b] that of block b), on
   `threads` threads (this one and threads - 1 workers); scratch: threads x n_scratch floats
   (n_scratch >= snnpb_scratch_floats()); returns the threads that ran (fewer if the system would
   not start more). One pass at a time: a second caller waits. */
int snnpb_pass(int threads, int n_blocks, int C, const rowbits *m, const float *x, const float *t, const float *mask, const float *sc,
               const float *sct, const float *w1, const float *w2, const float *w2t, float *scratch, long n_scratch,
               float *g_h_vi, float *g_vr_h, float *g_sc, float *e, const int *concept, int n_concepts,
               float *sum_h_vi, float *sum_vr_h, float *sum_sc) {
  pthread_mutex_lock(&one_pass);
  int workers = threads > 1 ? start_workers(threads - 1) : 0;
  job.threads = MIN(threads, workers + 1);
  job.n_blocks = n_blocks; job.C = C; job.next = 0; job.threads_done = 0;
  job.concept = concept; job.n_concepts = n_concepts; job.sum_h_vi = sum_h_vi; job.sum_vr_h = sum_vr_h; job.sum_sc = sum_sc;
  job.m = m; job.x = x; job.t = t; job.mask = mask; job.sc = sc; job.sct = sct; job.w1 = w1; job.w2 = w2; job.w2t = w2t;
  job.scratch = scratch; job.n_scratch = n_scratch; job.g_h_vi = g_h_vi; job.g_vr_h = g_vr_h; job.g_sc = g_sc; job.e = e;
  int used = job.threads;
  if (used > 1) {
    __atomic_store_n(&acknowledged, 0, __ATOMIC_RELAXED);
    pthread_mutex_lock(&lock);
    generation++;
    pthread_cond_broadcast(&wake);
    pthread_mutex_unlock(&lock);
  }
  thread_blocks(0);
  if (used > 1) wait_until(&acknowledged, workers);
  pthread_mutex_unlock(&one_pass);
  return used;
}
