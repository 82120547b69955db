/*
 * realtime_loop_mimo: a fixed-rate control loop skeleton around a multi-axis
 * hystcomp controller file (`hystcomp.save(MimoController(...), path)` from
 * Python) and a multi-input plant model file (a "Hammerstein" or "LFR" model,
 * or a "StateSpace": the stage with its actuators' hysteresis).
 *
 *   realtime_loop_mimo CONTROLLER.json PLANT.json [SAMPLES [FREQUENCY_HZ]]
 *
 * The loop runs at the controller's own sample time (hystcomp_controller_dt();
 * default 20000 samples), woken by clock_nanosleep(CLOCK_MONOTONIC,
 * TIMER_ABSTIME) at absolute deadlines, as examples/c/realtime_loop.c does.
 * Each period it
 *
 *   1. reads the p sensors (here: the simulated stage, the plant file),
 *   2. calls hystcomp_controller_step_vec() with the p references for this
 *      sample and those hystcomp_controller_delay() samples ahead (the scan is
 *      known in advance, so the compensators get their preview),
 *   3. writes the m commands to the actuators (here: the plant file, stepped
 *      with hystcomp_operator_step_vec(), one sample of computation delay).
 *
 * The scan: output i follows a triangle from 0.1 to 0.9 output units at
 * FREQUENCY_HZ (default 25 Hz), starting from its middle, rising, with a
 * phase lag of i / (2 p) of a period behind output 0 (for two outputs, an x-y
 * scan whose axes are a quarter period apart). At the end it prints
 * tab-separated lines: samples, period_ns, step_p50_ns, step_p99_ns,
 * step_max_ns (the vector step's latency), overruns, scan_hz, and one line
 * `e_max_percent <i> <value>` per output: max |r_i - y_i| over the last scan
 * period, in percent of the range. Nothing allocates after the setup.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "hystcomp.h"
#include "rt_clock.h"

/* The scan's lowest and highest position (output units). */
#define LO 0.1
#define HI 0.9

static void fail(hystcomp_result r, const char *what)
{
    fprintf(stderr, "realtime_loop_mimo: %s: %s (%s: %s)\n", what, hystcomp_result_name(r),
            hystcomp_last_error_parameter(), hystcomp_last_error_message());
    exit(1);
}

/* The references of sample k: output i's triangle, from its middle, rising,
   i / (2 p) of a period behind output 0. */
static void scan(double *r, size_t p, long k, double dt, double f)
{
    for (size_t i = 0; i < p; i++) {
        double phase = fmod((double)k * dt * f + 0.25 - (double)i / (2.0 * (double)p) + 1.0, 1.0);
        double tri = phase < 0.5 ? 2.0 * phase : 2.0 - 2.0 * phase;
        r[i] = LO + (HI - LO) * tri;
    }
}

/* ---- the simulated stage (replace with the hardware's I/O) ---- */
typedef struct {
    hystcomp_operator *plant;
    size_t m, p;
    double *y;      /* the positions (p) */
    double *u_late; /* the commands applied one sample late (m) */
    double *u_now;  /* this sample's commands, waiting (m) */
} stage;

static void write_actuators(stage *s, const double *u)
{
    for (size_t j = 0; j < s->m; j++) {
        s->u_now[j] = s->u_late[j];
        s->u_late[j] = u[j];
    }
    hystcomp_result res = hystcomp_operator_step_vec(s->plant, s->u_now, s->m, s->y, s->p);
    if (res != HYSTCOMP_RESULT_OK)
        fail(res, "plant");
}

int main(int argc, char **argv)
{
    if (argc < 3 || argc > 5) {
        fprintf(stderr, "usage: realtime_loop_mimo CONTROLLER.json PLANT.json [SAMPLES [FREQUENCY_HZ]]\n");
        return 2;
    }
    hystcomp_controller *c = NULL;
    hystcomp_result res = hystcomp_controller_load_path(argv[1], &c);
    if (res != HYSTCOMP_RESULT_OK)
        fail(res, argv[1]);
    long n = argc > 3 ? atol(argv[3]) : 20000;
    double f = argc > 4 ? atof(argv[4]) : 25.0;
    if (n < 1 || !(f > 0.0)) {
        fprintf(stderr, "realtime_loop_mimo: SAMPLES must be >= 1 and FREQUENCY_HZ > 0\n");
        return 2;
    }
    stage s = {NULL, hystcomp_controller_outputs(c), hystcomp_controller_inputs(c), NULL, NULL, NULL};
    res = hystcomp_operator_load_path(argv[2], &s.plant);
    if (res != HYSTCOMP_RESULT_OK)
        fail(res, argv[2]);
    if (hystcomp_operator_inputs(s.plant) != s.m || hystcomp_operator_outputs(s.plant) != s.p) {
        fprintf(stderr, "realtime_loop_mimo: %s has %zu inputs and %zu outputs; the controller "
                        "drives %zu and reads %zu\n",
                argv[2], hystcomp_operator_inputs(s.plant), hystcomp_operator_outputs(s.plant), s.m,
                s.p);
        return 1;
    }
    const size_t m = s.m, p = s.p;
    const double dt = hystcomp_controller_dt(c);
    const long delay = (long)hystcomp_controller_delay(c);
    const long long period = (long long)llround(dt * 1e9);

    /* Setup: every buffer allocated before the loop starts. */
    long long *step_ns = malloc(sizeof(long long) * (size_t)n);
    double *err = malloc(sizeof(double) * (size_t)n * p);
    double *work = calloc(3 * p + 3 * m, sizeof(double));
    if (!step_ns || !err || !work) {
        fprintf(stderr, "realtime_loop_mimo: out of memory\n");
        return 1;
    }
    double *r = work, *r_ahead = work + p, *u = work + 2 * p;
    s.y = work + 2 * p + m;
    s.u_late = s.y + p;
    s.u_now = s.u_late + m;
    write_actuators(&s, s.u_late); /* the plant at rest: its outputs for zero commands */
    long overruns = 0;

    long long deadline = now_ns() + period;
    for (long k = 0; k < n; k++) {
        sleep_until(deadline);
        scan(r, p, k, dt, f);
        scan(r_ahead, p, k + delay, dt, f);
        long long t0 = now_ns();
        res = hystcomp_controller_step_vec(c, r, s.y, r_ahead, u);
        long long t1 = now_ns();
        if (res != HYSTCOMP_RESULT_OK)
            fail(res, "step_vec");
        for (size_t i = 0; i < p; i++)
            err[(size_t)k * p + i] = r[i] - s.y[i];
        write_actuators(&s, u);
        step_ns[k] = t1 - t0;
        deadline = next_deadline(deadline, period, now_ns(), &overruns);
    }

    long per = (long)llround(1.0 / (f * dt));
    long from = n > per ? n - per : 0;
    print_step_latency(step_ns, n, period);
    printf("overruns\t%ld\n", overruns);
    printf("scan_hz\t%g\n", f);
    for (size_t i = 0; i < p; i++) {
        double e_max = 0.0;
        for (long k = from; k < n; k++)
            if (fabs(err[(size_t)k * p + i]) > e_max)
                e_max = fabs(err[(size_t)k * p + i]);
        printf("e_max_percent\t%zu\t%.4f\n", i, e_max / (HI - LO) * 100.0);
    }

    free(work);
    free(err);
    free(step_ns);
    hystcomp_operator_free(s.plant);
    hystcomp_controller_free(c);
    return 0;
}
