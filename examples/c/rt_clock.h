/*
 * rt_clock.h: the monotonic clock of the real-time loop examples
 * (realtime_loop.c, realtime_loop_mimo.c): nanoseconds from and to a
 * timespec, the time now, a sleep until an absolute deadline, the next
 * deadline after an overrun, the comparison that sorts the measured
 * latencies, and the report of the step's latency that both print. Include
 * it after defining _POSIX_C_SOURCE 200809L and including <stdio.h>,
 * <stdlib.h> and <time.h>.
 */
#ifndef HYSTCOMP_RT_CLOCK_H
#define HYSTCOMP_RT_CLOCK_H

#define NS_PER_S 1000000000LL

static long long ts_ns(const struct timespec *t) { return (long long)t->tv_sec * NS_PER_S + t->tv_nsec; }

static struct timespec ns_ts(long long ns)
{
    struct timespec t;
    t.tv_sec = (time_t)(ns / NS_PER_S);
    t.tv_nsec = (long)(ns % NS_PER_S);
    return t;
}

static long long now_ns(void)
{
    struct timespec t;
    clock_gettime(CLOCK_MONOTONIC, &t);
    return ts_ns(&t);
}

/* Sleep until the absolute CLOCK_MONOTONIC time `deadline` (ns), so that
   lateness does not accumulate; a signal that wakes it early (EINTR) puts it
   back to sleep. */
static void sleep_until(long long deadline)
{
    struct timespec at = ns_ts(deadline);
    while (clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME, &at, NULL) != 0) {
    }
}

/* The deadline after `deadline`, one `period` on, for work that ended at
   `done`: when the work ended after it (an overrun, counted in *overruns),
   the missed periods are skipped, keeping the phase, instead of run back to
   back. */
static long long next_deadline(long long deadline, long long period, long long done, long *overruns)
{
    deadline += period;
    if (done > deadline) {
        ++*overruns;
        deadline += ((done - deadline) / period + 1) * period;
    }
    return deadline;
}

static int cmp_ll(const void *a, const void *b)
{
    long long x = *(const long long *)a, y = *(const long long *)b;
    return (x > y) - (x < y);
}

/* The index of the 99th percentile among `n` sorted samples. */
static long p99_index(long n) { return (long)((double)(n - 1) * 0.99); }

/* Sort the `n` step latencies `step_ns` in place and print the report's first
   lines, tab-separated: samples, period_ns, step_p50_ns, step_p99_ns,
   step_max_ns. */
static void print_step_latency(long long *step_ns, long n, long long period)
{
    qsort(step_ns, (size_t)n, sizeof(long long), cmp_ll);
    printf("samples\t%ld\n", n);
    printf("period_ns\t%lld\n", period);
    printf("step_p50_ns\t%lld\n", step_ns[n / 2]);
    printf("step_p99_ns\t%lld\n", step_ns[p99_index(n)]);
    printf("step_max_ns\t%lld\n", step_ns[n - 1]);
}

#endif
