/* A fused, compiled version of the training engine's pass (snnpb/engine.py, _Worker.run): forward
   Eq. (7)-(8), residual Eq. (12) and the hand-written backward pass of every block, with tanh and
   tanh' applied to the products' results while they are in registers. A measured prototype, not
   part of the package: benchmarks/bench_fused_kernel.py builds it, checks it against the engine and
   times it beside the engine and the SGEMM roofline (why it exists: the engine's library calls
   cannot come within 1.6x of the roofline, benchmarks/profile_engine.py).

   Layout: the engine's own arrays, feature-major per block, C samples a block (C a multiple of L):
     x (P, NX, C)  t (P, NMO, C)  mask (P, 1, C)  sc (P, NMO, NVR+1)  sct (P, NVR, NMO)
   Outputs per block, as the engine's partial arrays (without the factor 2 * scale):
     g_h_vi (P, NH, NX)  g_vr_h (P, NVR, NH+1)  g_sc (P, NMO, NVR+1)  e (P)
   Sizes are compile-time macros: NX = 1 + N_VI, NH, NVR, NMO. Portable C with GCC/Clang vector
   extensions (L floats a vector); on AVX-512 the clamp of tanh uses min/max instructions. */
#if defined(__AVX512F__)
#include <immintrin.h>
#endif

#define L 16                                   /* samples per vector */
typedef float v __attribute__((vector_size(L * 4)));
typedef int vi __attribute__((vector_size(L * 4)));
typedef float vu __attribute__((vector_size(L * 4), aligned(4), may_alias));  /* unaligned access */
#define NHB (NH + 1)                           /* [1; H] */
#define NVRB (NVR + 1)                         /* [1; VR] */
#define INL static inline __attribute__((always_inline))
#define NOINL static __attribute__((noinline))
#define UNROLL _Pragma("GCC unroll 16")
#define TS 4                                   /* sample vectors per forward tile */
#define TI 4                                   /* rows per forward tile */
#ifndef G1I                                    /* gradient tiles (rows x columns of accumulators) */
#define G1I 5                                  /* dE/dw_H<-VI: 20 x 28 */
#define G1K 4
#define G2I 3                                  /* dE/dw_VR<-H: 12 x 21 */
#define G2K 7
#define G3I 2                                  /* dE/dsC: NMO x 13 */
#define G3K 6
#endif

INL v load(const float *p) { return *(const vu *)p; }
INL void store(float *p, v a) { *(vu *)p = a; }
INL v splat(float a) { return (v){} + a; }

/* tanh by a rational approximation of float precision (the one Eigen uses), clamped where it is 1 */
INL v vtanh(v x) {
  const float clamp = 7.90531110763549805f;
#if defined(__AVX512F__) && L == 16
  x = (v)_mm512_min_ps(_mm512_max_ps((__m512)x, _mm512_set1_ps(-clamp)), _mm512_set1_ps(clamp));
#else
  vi hi = x > clamp, lo = x < -clamp;
  x = (v)(((vi)x & ~(hi | lo)) | ((vi)splat(clamp) & hi) | ((vi)splat(-clamp) & lo));
#endif
  v x2 = x * x;
  v p = x2 * -2.76076847742355e-16f + 2.00018790482477e-13f;
  p = x2 * p + -8.60467152213735e-11f;
  p = x2 * p + 5.12229709037114e-08f;
  p = x2 * p + 1.48572235717979e-05f;
  p = x2 * p + 6.37261928875436e-04f;
  p = x2 * p + 4.89352455891786e-03f;
  p = x * p;
  v q = x2 * 1.19825839466702e-06f + 1.18534705686654e-04f;
  q = x2 * q + 2.26843463243900e-03f;
  q = x2 * q + 4.89352518554385e-03f;
  return p / q;
}

enum { TANH, TANH_GRAD, RESIDUAL };  /* what is done to a product's result before it is stored */

/* n rows (from row 0 of w and out) x ns sample vectors (from sample s) of
   out = epi(w x): TANH tanh(a); TANH_GRAD a (1 - y^2), y = aux; RESIDUAL (a - aux) mask, e += out^2 */
INL void rows(int n, int ns, int epi, int K, const float *w, int ldw, const float *x, int C, int s,
              float *out, const float *aux, const float *mask, v *e) {
  v acc[TI][TS];
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < ns; b++) acc[a][b] = (v){};
  for (int k = 0; k < K; k++) {
    v xk[TS];
    UNROLL for (int b = 0; b < ns; b++) xk[b] = load(x + (long)k * C + s + b * L);
    UNROLL for (int a = 0; a < n; a++) {
      float wk = w[a * ldw + k];
      UNROLL for (int b = 0; b < ns; b++) acc[a][b] += xk[b] * wk;
    }
  }
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < ns; b++) {
    long o = (long)a * C + s + b * L;
    v y = acc[a][b];
    if (epi == TANH) y = vtanh(y);
    else if (epi == TANH_GRAD) { v t = load(aux + o); y = y * (1.f - t * t); }
    else { y = (y - load(aux + o)) * load(mask + s + b * L); e[b] += y * y; }
    store(out + o, y);
  }
}

/* out (M, C) = epi(w (M, K; row stride ldw) @ x (K, C)) for one block */
INL void layer(int epi, int M, int K, const float *w, int ldw, const float *x, int C, float *out,
               const float *aux, const float *mask, v *e) {
  int s = 0;
  for (; s + TS * L <= C; s += TS * L) {
    int i = 0;
    for (; i + TI <= M; i += TI) rows(TI, TS, epi, K, w + i * ldw, ldw, x, C, s, out + (long)i * C, aux ? aux + (long)i * C : 0, mask, e);
    for (; i < M; i++) rows(1, TS, epi, K, w + i * ldw, ldw, x, C, s, out + (long)i * C, aux ? aux + (long)i * C : 0, mask, e);
  }
  for (; s < C; s += L) {
    int i = 0;
    for (; i + TI <= M; i += TI) rows(TI, 1, epi, K, w + i * ldw, ldw, x, C, s, out + (long)i * C, aux ? aux + (long)i * C : 0, mask, e);
    for (; i < M; i++) rows(1, 1, epi, K, w + i * ldw, ldw, x, C, s, out + (long)i * C, aux ? aux + (long)i * C : 0, mask, e);
  }
}

/* an n x m tile of out (row stride ldo) = A (n, C) @ B (m, C)^T: lanes sum samples, then each other */
INL void gtile(int n, int m, const float *A, const float *B, int C, float *out, int ldo) {
  v acc[8][16];
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < m; b++) acc[a][b] = (v){};
  for (int s = 0; s < C; s += L) {
    v bk[16];
    UNROLL for (int b = 0; b < m; b++) bk[b] = load(B + (long)b * C + s);
    UNROLL for (int a = 0; a < n; a++) {
      v ai = load(A + (long)a * C + s);
      UNROLL for (int b = 0; b < m; b++) acc[a][b] += ai * bk[b];
    }
  }
  UNROLL for (int a = 0; a < n; a++) UNROLL for (int b = 0; b < m; b++) {
    float sum = 0.f;
    for (int l = 0; l < L; l++) sum += acc[a][b][l];
    out[(long)a * ldo + b] = sum;
  }
}

/* out (M, K) = A (M, C) @ B (K, C)^T for one block, in GI x GK tiles (then the rows and columns left) */
INL void grad(int GI, int GK, int M, int K, const float *A, const float *B, int C, float *out) {
  int i = 0;
  for (; i + GI <= M; i += GI) {
    int k = 0;
    for (; k + GK <= K; k += GK) gtile(GI, GK, A + (long)i * C, B + (long)k * C, C, out + (long)i * K + k, K);
    for (; k < K; k++) gtile(GI, 1, A + (long)i * C, B + (long)k * C, C, out + (long)i * K + k, K);
  }
  for (; i < M; i++) {
    int k = 0;
    for (; k + GK <= K; k += GK) gtile(1, GK, A + (long)i * C, B + (long)k * C, C, out + (long)i * K + k, K);
    for (; k < K; k++) gtile(1, 1, A + (long)i * C, B + (long)k * C, C, out + (long)i * K + k, K);
  }
}

/* the stages, each its own function so that each is compiled (and profiled) alone */
NOINL void hidden(const float *w1, const float *x, int C, float *h) { layer(TANH, NH, NX, w1, NX, x, C, h, 0, 0, 0); }
NOINL void visual(const float *w2, const float *hb, int C, float *vr) { layer(TANH, NVR, NHB, w2, NHB, hb, C, vr, 0, 0, 0); }
NOINL void residual(const float *sc, const float *vrb, int C, float *r, const float *t, const float *mask, v *e) {
  layer(RESIDUAL, NMO, NVRB, sc, NVRB, vrb, C, r, t, mask, e);
}
NOINL void back_visual(const float *sct, const float *r, int C, float *d_vr, const float *vr) { layer(TANH_GRAD, NVR, NMO, sct, NMO, r, C, d_vr, vr, 0, 0); }
NOINL void back_hidden(const float *w2t, const float *d_vr, int C, float *d_h, const float *h) { layer(TANH_GRAD, NH, NVR, w2t, NVR, d_vr, C, d_h, h, 0, 0); }
NOINL void grad_h_vi(const float *d_h, const float *x, int C, float *g) { grad(G1I, G1K, NH, NX, d_h, x, C, g); }
NOINL void grad_vr_h(const float *d_vr, const float *hb, int C, float *g) { grad(G2I, G2K, NVR, NHB, d_vr, hb, C, g); }
NOINL void grad_sc(const float *r, const float *vrb, int C, float *g) { grad(G3I, G3K, NMO, NVRB, r, vrb, C, g); }

/* one block; scratch: hb (NHB, C), vrb (NVRB, C), r (NMO, C), d_vr (NVR, C), d_h (NH, C) */
static void block(int C, const float *x, const float *t, const float *mask, const float *sc, const float *sct,
                  const float *w1, const float *w2, const float *w2t, float *hb, float *vrb, float *r, float *d_vr,
                  float *d_h, float *g_h_vi, float *g_vr_h, float *g_sc, float *e) {
  v e_lanes[TS] = {};
  for (int s = 0; s < C; s += L) { store(hb + s, splat(1.f)); store(vrb + s, splat(1.f)); }  /* bias rows */
  hidden(w1, x, C, hb + C);                          /* H = tanh(w_H<-VI [1; VI]), Eq. (7) */
  visual(w2, hb, C, vrb + C);                        /* VR = tanh(w_VR<-H [1; H]), Eq. (7) */
  residual(sc, vrb, C, r, t, mask, e_lanes);         /* r = (sC [1; VR] - MO_hat) mask, Eq. (8), (12) */
  back_visual(sct, r, C, d_vr, vrb + C);             /* sC[:, 1:]^T r (1 - VR^2) */
  back_hidden(w2t, d_vr, C, d_h, hb + C);            /* w_VR<-H[:, 1:]^T d_vr (1 - H^2) */
  v lanes = e_lanes[0] + e_lanes[1] + e_lanes[2] + e_lanes[3];
  float sum = 0.f;
  for (int l = 0; l < L; l++) sum += lanes[l];
  *e = sum;
  grad_h_vi(d_h, x, C, g_h_vi);                      /* d_h [1; VI]^T */
  grad_vr_h(d_vr, hb, C, g_vr_h);                    /* d_vr [1; H]^T */
  grad_sc(r, vrb, C, g_sc);                          /* r [1; VR]^T */
}

/* blocks [lo, hi); scratch: (NHB + NVRB + NMO + NVR + NH) * C floats of this caller's own */
void snnpb_pass(int lo, int hi, int C, const float *x, const float *t, const float *mask, const float *sc,
                const float *sct, const float *w1, const float *w2, const float *w2t, float *scratch,
                float *g_h_vi, float *g_vr_h, float *g_sc, float *e) {
  float *hb = scratch, *vrb = hb + (long)NHB * C, *r = vrb + (long)NVRB * C, *d_vr = r + (long)NMO * C, *d_h = d_vr + (long)NVR * C;
  for (int b = lo; b < hi; b++)
    block(C, x + (long)b * NX * C, t + (long)b * NMO * C, mask + (long)b * C, sc + (long)b * NMO * NVRB,
          sct + (long)b * NVR * NMO, w1, w2, w2t, hb, vrb, r, d_vr, d_h,
          g_h_vi + (long)b * NH * NX, g_vr_h + (long)b * NVR * NHB, g_sc + (long)b * NMO * NVRB, e + b);
}
