/*
 * bench_step: per-step latency of the C step functions, and C block throughput.
 *
 *   bench_step [BATCHES [BATCH [PREISACH.json]]]
 *
 * (defaults: 20000 batches of 64 steps; with a Preisach model file, its
 * forward and inverse steps are timed too).
 *
 * Each step function runs BATCHES batches of BATCH consecutive samples of a
 * decaying sine; each batch is timed with clock_gettime(CLOCK_MONOTONIC), and
 * the per-step time of a batch is its time / BATCH (this amortises the ~20 ns
 * cost of reading the clock). Prints one tab-separated line per operator:
 *
 *   name  median_ns  p99.9_ns  block_samples_per_s
 *
 * where the last column times the block function over 2^20 samples (best of
 * 15, in CPU time of the thread, CLOCK_THREAD_CPUTIME_ID, so that other
 * processes on a shared machine do not count; the step latencies are wall
 * time, CLOCK_MONOTONIC, as a real-time loop sees them). `python benchmarks/suite.py` builds and runs this program.
 */
#define _POSIX_C_SOURCE 199309L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "hystcomp.h"

#define BLOCK_LEN (1 << 20)

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

/* CPU time of this thread: what a block costs, without the time other
   processes on a shared machine took the core away. */
static double cpu_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}

static int cmp_double(const void *a, const void *b)
{
    double x = *(const double *)a, y = *(const double *)b;
    return (x > y) - (x < y);
}

static volatile double sink;

typedef double (*step_fn)(void *ctx, double u);
typedef void (*block_fn)(void *ctx, const double *in, double *out, size_t len);
typedef void (*reset_fn)(void *ctx);

static void report(const char *name, void *ctx, step_fn step, block_fn block, reset_fn reset,
                   const double *input, size_t input_len, long batches, long batch)
{
    double *per_step = malloc(sizeof(double) * (size_t)batches);
    double acc = 0.0;
    size_t k = 0;
    reset(ctx);
    /* Warm up caches and branch predictors. */
    for (long i = 0; i < 10000; i++) {
        acc += step(ctx, input[k]);
        k = (k + 1) % input_len;
    }
    for (long b = 0; b < batches; b++) {
        double t0 = now_ns();
        for (long i = 0; i < batch; i++) {
            acc += step(ctx, input[k]);
            if (++k == input_len)
                k = 0;
        }
        double t1 = now_ns();
        per_step[b] = (t1 - t0) / (double)batch;
    }
    qsort(per_step, (size_t)batches, sizeof(double), cmp_double);
    double median = per_step[batches / 2];
    double p999 = per_step[(long)((double)(batches - 1) * 0.999)];

    double *out = malloc(sizeof(double) * BLOCK_LEN);
    double *in = malloc(sizeof(double) * BLOCK_LEN);
    for (size_t i = 0; i < BLOCK_LEN; i++)
        in[i] = input[i % input_len];
    double best = 1e300;
    for (int r = 0; r < 15; r++) {
        reset(ctx);
        double t0 = cpu_ns();
        block(ctx, in, out, BLOCK_LEN);
        double t1 = cpu_ns();
        if (t1 - t0 < best)
            best = t1 - t0;
        acc += out[BLOCK_LEN - 1];
    }
    sink = acc;
    printf("%s\t%.3f\t%.3f\t%.6g\n", name, median, p999, BLOCK_LEN / (best * 1e-9));
    fflush(stdout);
    free(out);
    free(in);
    free(per_step);
}

/* Play. */
typedef struct {
    hystcomp_play_params p;
    hystcomp_play_state s;
} play_ctx;
static double play_step(void *c, double u)
{
    play_ctx *x = c;
    return hystcomp_play_step(&x->p, &x->s, u);
}
static void play_block(void *c, const double *in, double *out, size_t len)
{
    play_ctx *x = c;
    hystcomp_play_block(&x->p, &x->s, in, out, len);
}
static void play_reset(void *c)
{
    play_ctx *x = c;
    hystcomp_play_state_init(&x->p, &x->s);
}

/* Prandtl-Ishlinskii family (forward, exact inverse, inverse-play). */
typedef struct {
    hystcomp_pi_params p;
    hystcomp_pi_state s;
} pi_ctx;
static double pi_step(void *c, double u)
{
    pi_ctx *x = c;
    return hystcomp_pi_step(&x->p, &x->s, u);
}
static void pi_block(void *c, const double *in, double *out, size_t len)
{
    pi_ctx *x = c;
    hystcomp_pi_block(&x->p, &x->s, in, out, len);
}
static void pi_reset(void *c)
{
    pi_ctx *x = c;
    hystcomp_pi_state_init(&x->p, &x->s);
}

/* PID (caller-allocated). */
typedef struct {
    hystcomp_pid_params p;
    hystcomp_pid_state s;
} pid_ctx;
static double pid_step(void *c, double e)
{
    pid_ctx *x = c;
    return hystcomp_pid_step(&x->p, &x->s, e);
}
static void pid_block(void *c, const double *in, double *out, size_t len)
{
    pid_ctx *x = c;
    hystcomp_pid_block(&x->p, &x->s, in, out, len);
}
static void pid_reset(void *c)
{
    pid_ctx *x = c;
    hystcomp_pid_state_init(&x->s);
}

/* Handles: transfer function, repetitive control, Preisach and its inverse. */
static double tf_step(void *c, double x) { return hystcomp_tf_step(c, x); }
static void tf_block(void *c, const double *in, double *out, size_t len)
{
    hystcomp_tf_block(c, in, out, len);
}
static void tf_reset(void *c) { hystcomp_tf_reset(c); }
static double rc_step(void *c, double x) { return hystcomp_rc_step(c, x); }
static void rc_block(void *c, const double *in, double *out, size_t len)
{
    hystcomp_rc_block(c, in, out, len);
}
static void rc_reset(void *c) { hystcomp_rc_reset(c); }
static double pr_step(void *c, double x) { return hystcomp_preisach_step(c, x); }
static void pr_block(void *c, const double *in, double *out, size_t len)
{
    hystcomp_preisach_block(c, in, out, len);
}
static void pr_reset(void *c) { hystcomp_preisach_reset(c); }
static double pri_step(void *c, double x) { return hystcomp_preisach_inverse_step(c, x); }
static void pri_block(void *c, const double *in, double *out, size_t len)
{
    hystcomp_preisach_inverse_block(c, in, out, len);
}
static void pri_reset(void *c) { hystcomp_preisach_inverse_reset(c); }

static void check(hystcomp_result r, const char *what)
{
    if (r != HYSTCOMP_RESULT_OK) {
        fprintf(stderr, "bench_step: %s: %s (%s: %s)\n", what, hystcomp_result_name(r),
                hystcomp_last_error_parameter(), hystcomp_last_error_message());
        exit(1);
    }
}

int main(int argc, char **argv)
{
    long batches = argc > 1 ? atol(argv[1]) : 20000;
    long batch = argc > 2 ? atol(argv[2]) : 64;
    if (batches < 10 || batch < 1) {
        fprintf(stderr, "usage: bench_step [BATCHES>=10 [BATCH>=1]]\n");
        return 2;
    }

    /* Shan & Leang's forward P-I model: r_j = rho j, w_j = lam exp(-delta r_j) rho. */
    enum { N = 8 };
    const double rho = 0.0919, lam = 0.0211, delta = -6.2904, g0 = 0.7938, g1 = 0.0295;
    double thr[N], w[N];
    for (int j = 0; j < N; j++) {
        thr[j] = rho * (j + 1);
        w[j] = lam * exp(-delta * thr[j]) * rho;
    }

    enum { LEN = 4096 };
    static double u[LEN], v[LEN];
    for (int i = 0; i < LEN; i++) {
        double t = (double)i / LEN;
        u[i] = 2.0 * (1.0 - 0.5 * t) * sin(2.0 * 3.14159265358979323846 * 9.0 * t);
    }

    printf("name\tmedian_ns\tp999_ns\tblock_samples_per_s\n");

    play_ctx play;
    check(hystcomp_play_init(&play.p, 0.5, 0.0), "play");
    report("play", &play, play_step, play_block, play_reset, u, LEN, batches, batch);

    pi_ctx fwd, inv, ip;
    check(hystcomp_pi_init(&fwd.p, thr, w, NULL, N, 1.0, g0, g1, 0.0), "pi");
    report("pi_n8", &fwd, pi_step, pi_block, pi_reset, u, LEN, batches, batch);

    /* The inverse is driven by the forward model's output, its natural input. */
    pi_reset(&fwd);
    hystcomp_pi_block(&fwd.p, &fwd.s, u, v, LEN);
    check(hystcomp_pi_inverse(&fwd.p, &inv.p), "inverse");
    report("pi_inverse_n8", &inv, pi_step, pi_block, pi_reset, v, LEN, batches, batch);

    check(hystcomp_inverse_play_init(&ip.p, thr, w, N, 1.26, 1.0, 0.0), "inverse-play");
    report("inverse_play_n8", &ip, pi_step, pi_block, pi_reset, v, LEN, batches, batch);

    pid_ctx pid;
    check(hystcomp_pid_init(&pid.p, 0.3, 0.05, 0.1, -10.0, 10.0, 1e-4), "pid");
    report("pid", &pid, pid_step, pid_block, pid_reset, u, LEN, batches, batch);

    const double num[3] = {0.0, 0.02, 0.01}, den[3] = {1.0, -1.6, 0.64};
    hystcomp_tf *tf;
    check(hystcomp_tf_new(num, 3, den, 3, 1e-4, &tf), "tf");
    report("discrete_tf_order2", tf, tf_step, tf_block, tf_reset, u, LEN, batches, batch);
    hystcomp_tf_free(tf);

    /* A 10 Hz scan at 10 kHz: N = 1000, Shan & Leang's m1 = 6. */
    hystcomp_rc *rc;
    check(hystcomp_rc_new(1000, 0.5, 1.0 - 0.85492, -0.85492, 6, 3, &rc), "rc");
    report("repetitive_n1000", rc, rc_step, rc_block, rc_reset, u, LEN, batches, batch);
    hystcomp_rc_free(rc);

    if (argc > 3) {
        hystcomp_preisach *pr;
        hystcomp_preisach_inverse *pri;
        check(hystcomp_preisach_load_path(argv[3], &pr), argv[3]);
        check(hystcomp_preisach_inverse_new(pr, &pri), "preisach inverse");
        report("preisach", pr, pr_step, pr_block, pr_reset, u, LEN, batches, batch);
        /* The inverse is driven by the forward model's output. */
        pr_reset(pr);
        hystcomp_preisach_block(pr, u, v, LEN);
        report("preisach_inverse", pri, pri_step, pri_block, pri_reset, v, LEN, batches, batch);
        hystcomp_preisach_inverse_free(pri);
        hystcomp_preisach_free(pr);
    }
    return 0;
}
