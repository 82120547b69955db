/* How many double-precision vector operations this CPU issues per second in
 * the mix of the time-parallel P-I kernel for n = 8 plays, and so the most
 * samples per second any kernel of that arithmetic can reach on one thread.
 *
 *   gcc -O2 -mavx2 benchmarks/fp_issue.c -o /tmp/fp_issue && /tmp/fp_issue
 *
 * Per four samples (one AVX2 vector step of four blocks) the kernel performs
 * 52 vector operations: the affine input map (mul, add), eight plays (add,
 * sub, min, max each), eight weight products, seven additions of the pairwise
 * sum and the output's affine map (mul, two adds): 26 additions or
 * subtractions, 16 minima or maxima, 10 multiplications. This loop issues
 * that mix, and each kind alone, in 13 independent chains held in registers
 * (enough to cover every latency). CPU time of the thread, best of 7. */
#include <immintrin.h>
#include <stdio.h>
#include <time.h>

static double cpu_seconds(void) {
    struct timespec t;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
    return t.tv_sec + 1e-9 * t.tv_nsec;
}

#define REPS 20000000L

/* Half of the mix (13 additions or subtractions, 8 minima or maxima, 5
 * multiplications), spread evenly over the chains. */
#define HALF \
        a0 = _mm256_add_pd(a0, b); \
        a1 = _mm256_max_pd(a1, b); \
        a2 = _mm256_mul_pd(a2, b); \
        a3 = _mm256_add_pd(a3, b); \
        a4 = _mm256_max_pd(a4, b); \
        a5 = _mm256_add_pd(a5, b); \
        a6 = _mm256_add_pd(a6, b); \
        a7 = _mm256_mul_pd(a7, b); \
        a8 = _mm256_max_pd(a8, b); \
        a9 = _mm256_add_pd(a9, b); \
        a10 = _mm256_add_pd(a10, b); \
        a11 = _mm256_max_pd(a11, b); \
        a12 = _mm256_mul_pd(a12, b); \
        a0 = _mm256_add_pd(a0, b); \
        a1 = _mm256_max_pd(a1, b); \
        a2 = _mm256_add_pd(a2, b); \
        a3 = _mm256_add_pd(a3, b); \
        a4 = _mm256_max_pd(a4, b); \
        a5 = _mm256_mul_pd(a5, b); \
        a6 = _mm256_add_pd(a6, b); \
        a7 = _mm256_add_pd(a7, b); \
        a8 = _mm256_max_pd(a8, b); \
        a9 = _mm256_add_pd(a9, b); \
        a10 = _mm256_mul_pd(a10, b); \
        a11 = _mm256_max_pd(a11, b); \
        a12 = _mm256_add_pd(a12, b);
#define MIX HALF HALF

/* One operation on each of the 13 chains. */
#define ALL(OP)                                                                   \
    a0 = OP(a0, b); a1 = OP(a1, b); a2 = OP(a2, b); a3 = OP(a3, b); a4 = OP(a4, b); \
    a5 = OP(a5, b); a6 = OP(a6, b); a7 = OP(a7, b); a8 = OP(a8, b); a9 = OP(a9, b); \
    a10 = OP(a10, b); a11 = OP(a11, b); a12 = OP(a12, b);
#define FOUR(OP) ALL(OP) ALL(OP) ALL(OP) ALL(OP)

/* Operations per second of 52 operations `BODY` per round. */
#define RATE(NAME, BODY)                                                        \
    static double NAME(void) {                                                  \
        __m256d b = _mm256_set1_pd(0.999999);                                   \
        __m256d a0 = _mm256_set1_pd(1.0), a1 = a0, a2 = a0, a3 = a0, a4 = a0,   \
                a5 = a0, a6 = a0, a7 = a0, a8 = a0, a9 = a0, a10 = a0, a11 = a0,   \
                a12 = a0;                                                       \
        double best = 1e30;                                                     \
        for (int k = 0; k < 7; k++) {                                           \
            double t0 = cpu_seconds();                                          \
            for (long r = 0; r < REPS; r++) {                                   \
                BODY                                                            \
                __asm__ volatile("" : "+x"(a0), "+x"(a1), "+x"(a2), "+x"(a3),   \
                                 "+x"(a4), "+x"(a5), "+x"(a6), "+x"(a7),        \
                                 "+x"(a8), "+x"(a9), "+x"(a10), "+x"(a11),      \
                                 "+x"(a12));                                    \
            }                                                                   \
            double t = cpu_seconds() - t0;                                      \
            if (t < best) best = t;                                             \
        }                                                                       \
        double v[4];                                                            \
        _mm256_storeu_pd(v, _mm256_add_pd(a0, a11));                            \
        if (v[0] == 12345.678) printf(" ");                                     \
        return 52.0 * REPS / best;                                              \
    }

RATE(rate_mix, MIX)
RATE(rate_add, FOUR(_mm256_add_pd))
RATE(rate_max, FOUR(_mm256_max_pd))
RATE(rate_mul, FOUR(_mm256_mul_pd))

int main(void) {
    double mix = rate_mix();
    printf("256-bit operations per ns: add %.2f, max %.2f, mul %.2f, the P-I mix %.2f\n",
           rate_add() * 1e-9, rate_max() * 1e-9, rate_mul() * 1e-9, mix * 1e-9);
    printf("so a kernel of 52 such operations per 4 samples runs at most %.0f M samples/s "
           "on one thread\n",
           mix / 13.0 * 1e-6);
    return 0;
}
