/*
 * bench_step: per-step latency of the C step functions, and C block throughput.
 *
 *   bench_step [BATCHES [BATCH [PREISACH.json]]]
 *
 * (defaults: 20000 batches of 64 steps; with a Preisach model file, its
 * forward and inverse steps are timed too, and its forward step through the
 * generic operator handle).
 *
 * Each step function runs BATCHES batches of BATCH consecutive samples of a
 * decaying sine; each batch is timed with clock_gettime(CLOCK_MONOTONIC), and
 * the per-step time of a batch is its time / BATCH (this amortises the cost
 * of reading the clock, which is of the order of a step). Prints one tab-separated line per operator:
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

/* Caller-allocated models (play, P-I family, PID): parameters and state in
   one context struct, and the step/block/reset adapters that report() calls.
   RESET is the call that puts x->s back at the initial state. */
#define FIXED_MODEL(NAME, RESET)                                                  \
    typedef struct {                                                              \
        hystcomp_##NAME##_params p;                                               \
        hystcomp_##NAME##_state s;                                                \
    } NAME##_ctx;                                                                 \
    static double NAME##_step(void *c, double u)                                  \
    {                                                                             \
        NAME##_ctx *x = c;                                                        \
        return hystcomp_##NAME##_step(&x->p, &x->s, u);                           \
    }                                                                             \
    static void NAME##_block(void *c, const double *in, double *out, size_t len)  \
    {                                                                             \
        NAME##_ctx *x = c;                                                        \
        hystcomp_##NAME##_block(&x->p, &x->s, in, out, len);                      \
    }                                                                             \
    static void NAME##_reset(void *c)                                             \
    {                                                                             \
        NAME##_ctx *x = c;                                                        \
        RESET;                                                                    \
    }

FIXED_MODEL(play, hystcomp_play_state_init(&x->p, &x->s))
FIXED_MODEL(pi, hystcomp_pi_state_init(&x->p, &x->s))
FIXED_MODEL(pid, hystcomp_pid_state_init(&x->s))

/* Opaque handles (transfer function, repetitive control, Preisach and its
   inverse, the generic operator): the handle is the context. */
#define HANDLE_MODEL(NAME)                                                        \
    static double NAME##_step(void *c, double x) { return hystcomp_##NAME##_step(c, x); } \
    static void NAME##_block(void *c, const double *in, double *out, size_t len)  \
    {                                                                             \
        hystcomp_##NAME##_block(c, in, out, len);                                 \
    }                                                                             \
    static void NAME##_reset(void *c) { hystcomp_##NAME##_reset(c); }

HANDLE_MODEL(tf)
HANDLE_MODEL(rc)
HANDLE_MODEL(preisach)
HANDLE_MODEL(preisach_inverse)
HANDLE_MODEL(operator)

/* The deployable controller: reference in, measurement 0.9 of it (a tracking
   error the PID, the RC and the compensator all act on), no preview. The
   block form takes the input as both reference and measurement. */
static double controller_step(void *c, double r)
{
    double u = 0.0;
    hystcomp_controller_step(c, r, 0.9 * r, NAN, &u);
    return u;
}
static void controller_block(void *c, const double *in, double *out, size_t len)
{
    hystcomp_controller_block(c, in, in, out, len);
}
static void controller_reset(void *c) { hystcomp_controller_reset(c); }

/* Time the model NAME's adapters on context CTX over INPUT. */
#define REPORT(LABEL, CTX, NAME, INPUT)                                           \
    report(LABEL, CTX, NAME##_step, NAME##_block, NAME##_reset, INPUT, LEN, batches, batch)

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
    REPORT("play", &play, play, u);

    pi_ctx fwd, inv, ip;
    check(hystcomp_pi_init(&fwd.p, thr, w, NULL, N, 1.0, g0, g1, 0.0), "pi");
    REPORT("pi_n8", &fwd, pi, u);

    /* The inverse is driven by the forward model's output, its natural input. */
    pi_reset(&fwd);
    hystcomp_pi_block(&fwd.p, &fwd.s, u, v, LEN);
    check(hystcomp_pi_inverse(&fwd.p, &inv.p), "inverse");
    REPORT("pi_inverse_n8", &inv, pi, v);

    check(hystcomp_inverse_play_init(&ip.p, thr, w, N, 1.26, 1.0, 0.0), "inverse-play");
    REPORT("inverse_play_n8", &ip, pi, v);

    /* The same forward P-I model through the generic operator handle (one heap
       allocation at load, then the same step: the cost of the dispatch). */
    char json[2048];
    int at = snprintf(json, sizeof json,
                      "{\"schema\": 1, \"kind\": \"PrandtlIshlinskii\", \"params\": "
                      "{\"g0\": %.17g, \"g1\": %.17g, \"thresholds\": [", g0, g1);
    for (int j = 0; j < N; j++)
        at += snprintf(json + at, sizeof json - (size_t)at, "%s%.17g", j ? ", " : "", thr[j]);
    at += snprintf(json + at, sizeof json - (size_t)at, "], \"weights\": [");
    for (int j = 0; j < N; j++)
        at += snprintf(json + at, sizeof json - (size_t)at, "%s%.17g", j ? ", " : "", w[j]);
    snprintf(json + at, sizeof json - (size_t)at, "]}}");
    hystcomp_operator *op;
    check(hystcomp_operator_load_buffer((const uint8_t *)json, strlen(json), &op), "operator");
    REPORT("operator_pi_n8", op, operator, u);
    hystcomp_operator_free(op);

    pid_ctx pid;
    check(hystcomp_pid_init(&pid.p, 0.3, 0.05, 0.1, -10.0, 10.0, 1e-4), "pid");
    REPORT("pid", &pid, pid, u);

    const double num[3] = {0.0, 0.02, 0.01}, den[3] = {1.0, -1.6, 0.64};
    hystcomp_tf *tf;
    check(hystcomp_tf_new(num, 3, den, 3, 1e-4, &tf), "tf");
    REPORT("discrete_tf_order2", tf, tf, u);
    hystcomp_tf_free(tf);

    /* A 10 Hz scan at 10 kHz: N = 1000, Shan & Leang's m1 = 6. */
    hystcomp_rc *rc;
    check(hystcomp_rc_new(1000, 0.5, 1.0 - 0.85492, -0.85492, 6, 3, &rc), "rc");
    REPORT("repetitive_n1000", rc, rc, u);
    hystcomp_rc_free(rc);

    /* The controller a design deploys at 10 kHz: PID, an RC for a 25 Hz scan
       (N = 400, m1 = 6, Q at 250 Hz) and the inverse-play compensator above
       with 8 plays, limits on the command, a 4-sample preview. */
    at = snprintf(json, sizeof json,
                  "{\"schema\": 1, \"kind\": \"Controller\", \"params\": {"
                  "\"pid\": {\"schema\": 1, \"kind\": \"PID\", \"params\": "
                  "{\"kp\": 0.3, \"ki\": 0.05, \"kd\": 0.1, \"dt\": 1e-4}}, "
                  "\"rc\": {\"schema\": 1, \"kind\": \"RepetitiveControl\", \"params\": "
                  "{\"period\": 400, \"k_rc\": 0.5, \"q\": [0.14508, -0.85492], \"m1\": 6}}, "
                  "\"compensator\": {\"schema\": 1, \"kind\": \"InversePlay\", \"params\": "
                  "{\"k\": 1.26, \"thresholds\": [");
    for (int j = 0; j < N; j++)
        at += snprintf(json + at, sizeof json - (size_t)at, "%s%.17g", j ? ", " : "", thr[j]);
    at += snprintf(json + at, sizeof json - (size_t)at, "], \"weights\": [");
    for (int j = 0; j < N; j++)
        at += snprintf(json + at, sizeof json - (size_t)at, "%s%.17g", j ? ", " : "", w[j]);
    snprintf(json + at, sizeof json - (size_t)at,
             "]}}, \"dt\": 1e-4, \"delay\": 4, \"u_min\": -10, \"u_max\": 10}}");
    hystcomp_controller *ctl;
    check(hystcomp_controller_load_buffer((const uint8_t *)json, strlen(json), &ctl), "controller");
    REPORT("controller_pid_rc_ip8", ctl, controller, u);
    hystcomp_controller_free(ctl);

    if (argc > 3) {
        hystcomp_preisach *pr;
        hystcomp_preisach_inverse *pri;
        check(hystcomp_preisach_load_path(argv[3], &pr), argv[3]);
        check(hystcomp_preisach_inverse_new(pr, &pri), "preisach inverse");
        REPORT("preisach", pr, preisach, u);
        /* The inverse is driven by the forward model's output. */
        preisach_reset(pr);
        hystcomp_preisach_block(pr, u, v, LEN);
        REPORT("preisach_inverse", pri, preisach_inverse, v);
        hystcomp_preisach_inverse_free(pri);
        hystcomp_preisach_free(pr);
        check(hystcomp_operator_load_path(argv[3], &op), argv[3]);
        REPORT("operator_preisach", op, operator, u);
        hystcomp_operator_free(op);
    }
    return 0;
}
