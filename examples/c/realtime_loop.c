/*
 * realtime_loop: a fixed-rate control loop skeleton around a hystcomp
 * controller file (`hystcomp design ... -o controller.json`, or
 * `hystcomp.save(controller, path)` from Python).
 *
 *   realtime_loop CONTROLLER.json [SAMPLES [PLANT.json]]
 *
 * The loop runs at the controller's own sample time (hystcomp_controller_dt(),
 * 10 kHz for a 1e-4 s design; default 20000 samples, 2 s), woken by
 * clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME) at absolute deadlines, so
 * that lateness does not accumulate. Each period it
 *
 *   1. reads the sensor (here: a simulated stage, below),
 *   2. calls hystcomp_controller_step() with the reference for this sample and
 *      the reference hystcomp_controller_delay() samples ahead (a scan is
 *      known in advance, so the compensator gets its preview),
 *   3. writes the command to the actuator (here: the simulated stage).
 *
 * The reference is the triangle scan the controller was designed for
 * (hystcomp_controller_scan(): the file's meta.scan, which hystcomp design
 * writes), else a 25 Hz triangle from 0.1 to 0.9 output units. The simulated
 * stage stands in for hardware: the plant model PLANT.json when given (the
 * controller.plant.json hystcomp design writes beside controller.json: the
 * identified H, G and offset, run through the generic operator handle), else
 * one play operator (backlash of half-width 0.05) plus the command, into a
 * first-order lag at 800 Hz; one sample of computation delay either way.
 * Replace read_sensor() and write_actuator() with the real I/O.
 *
 * The time of each hystcomp_controller_step() call is measured with
 * clock_gettime(CLOCK_MONOTONIC); at the end it prints tab-separated lines:
 *
 *   samples, period_ns, step_p50_ns, step_p99_ns, step_max_ns (the step's latency),
 *   wake_p99_ns, wake_max_ns (how late the loop woke after its deadline),
 *   overruns (periods whose work ended after the next deadline; the loop
 *   then skips the missed periods, keeping its phase),
 *   e_max_percent (max |r - y| over the last scan period, % of the range).
 *
 * Production loops also lock memory (mlockall), pin the thread to an
 * isolated core and run it under SCHED_FIFO; those need privileges and are
 * left to the integrator (see docs/capi.md). Nothing here allocates after
 * the setup.
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>

#include "hystcomp.h"
#include "rt_clock.h"


/* ---- the simulated stage (replace with the hardware's I/O) ---- */
typedef struct {
    hystcomp_operator *plant; /* a plant model file, or NULL: the backlash below */
    double play;   /* backlash output */
    double y;      /* the position */
    double u_late; /* the command applied one sample late */
    double a;      /* lag pole */
} stage;

static double read_sensor(const stage *s) { return s->y; }

static void write_actuator(stage *s, double u)
{
    double x = s->u_late;
    s->u_late = u;
    if (s->plant) {
        s->y = hystcomp_operator_step(s->plant, x);
        return;
    }
    const double r = 0.05;
    if (s->play < x - r)
        s->play = x - r;
    if (s->play > x + r)
        s->play = x + r;
    double h = 0.5 * x + 0.5 * s->play;
    s->y = s->a * s->y + (1.0 - s->a) * h;
}

/* ---- the reference: the designed triangle scan ---- */
typedef struct {
    double frequency_hz, lo, hi;
} scan;

/* Sample k of the triangle from the scan's middle, rising, as hystcomp design
   scans it (Design.reference): a controller with a periodic feedforward plays
   its period from there, so the scan must start in that phase. */
static double triangle(const scan *sc, long k, double dt)
{
    double phase = fmod((double)k * dt * sc->frequency_hz + 0.25, 1.0);
    double tri = phase < 0.5 ? 2.0 * phase : 2.0 - 2.0 * phase;
    return sc->lo + (sc->hi - sc->lo) * tri;
}

static void fail(hystcomp_result r, const char *what)
{
    fprintf(stderr, "realtime_loop: %s: %s (%s: %s)\n", what, hystcomp_result_name(r),
            hystcomp_last_error_parameter(), hystcomp_last_error_message());
    exit(1);
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 4) {
        fprintf(stderr, "usage: realtime_loop CONTROLLER.json [SAMPLES [PLANT.json]]\n");
        return 2;
    }
    long n = argc > 2 ? atol(argv[2]) : 20000;
    if (n < 1) {
        fprintf(stderr, "realtime_loop: SAMPLES must be >= 1\n");
        return 2;
    }
    hystcomp_controller *c = NULL;
    hystcomp_result res = hystcomp_controller_load_path(argv[1], &c);
    if (res != HYSTCOMP_RESULT_OK)
        fail(res, argv[1]);
    const double dt = hystcomp_controller_dt(c);
    const long delay = (long)hystcomp_controller_delay(c);
    scan sc = {25.0, 0.1, 0.9};
    if (hystcomp_controller_scan(c, &sc.frequency_hz, &sc.lo, &sc.hi) != HYSTCOMP_RESULT_OK)
        fprintf(stderr, "realtime_loop: %s holds no scan; a 25 Hz triangle 0.1 .. 0.9\n", argv[1]);
    stage s = {NULL, 0.0, 0.0, 0.0, exp(-2.0 * 3.14159265358979323846 * 800.0 * dt)};
    if (argc > 3) {
        res = hystcomp_operator_load_path(argv[3], &s.plant);
        if (res != HYSTCOMP_RESULT_OK)
            fail(res, argv[3]);
        s.y = hystcomp_operator_step(s.plant, 0.0); /* the plant at rest, command 0 */
    }
    const long long period = (long long)llround(dt * 1e9);

    /* Setup: every buffer allocated before the loop starts. */
    long long *step_ns = malloc(sizeof(long long) * (size_t)n);
    long long *wake_ns = malloc(sizeof(long long) * (size_t)n);
    double *err = malloc(sizeof(double) * (size_t)n);
    if (!step_ns || !wake_ns || !err) {
        fprintf(stderr, "realtime_loop: out of memory\n");
        return 1;
    }
    long overruns = 0;

    long long deadline = now_ns() + period;
    for (long k = 0; k < n; k++) {
        sleep_until(deadline);
        long long woke = now_ns();
        wake_ns[k] = woke - deadline;

        double y = read_sensor(&s);
        double r = triangle(&sc, k, dt);
        double r_ahead = triangle(&sc, k + delay, dt);
        double u = 0.0;
        long long t0 = now_ns();
        res = hystcomp_controller_step(c, r, y, r_ahead, &u);
        long long t1 = now_ns();
        if (res != HYSTCOMP_RESULT_OK)
            fail(res, "step");
        write_actuator(&s, u);

        step_ns[k] = t1 - t0;
        err[k] = r - y;
        deadline = next_deadline(deadline, period, now_ns(), &overruns);
    }

    /* The error over the last scan period (or the whole run if shorter). */
    long per = (long)llround(1.0 / (sc.frequency_hz * dt));
    long from = n > per ? n - per : 0;
    double e_max = 0.0;
    for (long k = from; k < n; k++)
        if (fabs(err[k]) > e_max)
            e_max = fabs(err[k]);

    print_step_latency(step_ns, n, period);
    qsort(wake_ns, (size_t)n, sizeof(long long), cmp_ll);
    printf("wake_p99_ns\t%lld\n", wake_ns[p99_index(n)]);
    printf("wake_max_ns\t%lld\n", wake_ns[n - 1]);
    printf("overruns\t%ld\n", overruns);
    printf("scan_hz\t%g\n", sc.frequency_hz);
    printf("e_max_percent\t%.3f\n", e_max / (sc.hi - sc.lo) * 100.0);

    free(err);
    free(wake_ns);
    free(step_ns);
    hystcomp_operator_free(s.plant);
    hystcomp_controller_free(c);
    return 0;
}
