/*
 * compensate: feedforward hysteresis compensation from C.
 *
 *   compensate MODEL.json [TRAJECTORY]
 *
 * Loads a hysteresis model saved by Python (hystcomp.save): any operator, a
 * Prandtl-Ishlinskii or inverse-play model, a Preisach model, ... through the
 * generic operator handle. Computes its inverse with the C API (exact for the
 * P-I family, numerical for a Preisach model) and feeds a desired trajectory
 * (one number per line, from TRAJECTORY or standard input; blank lines and
 * lines starting with '#' are skipped) through it sample by sample, as a
 * real-time loop would. Prints the compensated input, one sample per line,
 * with %.17g so that no digit is lost. Exits 1 with a one-line message on any
 * error.
 *
 * Build (see tests/test_capi.py or `make examples`):
 *   cc -O2 -Icrates/hystcomp-capi/include examples/c/compensate.c \
 *      target/release/libhystcomp_capi.a -lpthread -ldl -lm -o compensate
 */
#include <errno.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hystcomp.h"

static int fail(const char *what, hystcomp_result r)
{
    fprintf(stderr, "compensate: %s: %s (%s: %s)\n", what, hystcomp_result_name(r),
            hystcomp_last_error_parameter(), hystcomp_last_error_message());
    return 1;
}

int main(int argc, char **argv)
{
    if (argc < 2 || argc > 3) {
        fprintf(stderr, "usage: compensate MODEL.json [TRAJECTORY]\n");
        return 2;
    }

    /* The handles are the library's (one allocation each, here, at setup);
       the loop below never allocates. */
    hystcomp_operator *model, *inverse;
    hystcomp_result r = hystcomp_operator_load_path(argv[1], &model);
    if (r != HYSTCOMP_RESULT_OK)
        return fail(argv[1], r);
    r = hystcomp_operator_inverse(model, &inverse);
    if (r != HYSTCOMP_RESULT_OK) {
        char what[64];
        snprintf(what, sizeof what, "inverse of the %s model",
                 hystcomp_model_kind_name(hystcomp_operator_kind(model)));
        hystcomp_operator_free(model);
        return fail(what, r);
    }
    hystcomp_operator_free(model);

    FILE *in = stdin;
    if (argc == 3 && strcmp(argv[2], "-") != 0) {
        in = fopen(argv[2], "r");
        if (!in) {
            fprintf(stderr, "compensate: %s: %s\n", argv[2], strerror(errno));
            hystcomp_operator_free(inverse);
            return 1;
        }
    }

    char line[256];
    unsigned long lineno = 0;
    while (fgets(line, sizeof line, in)) {
        lineno++;
        char *p = line;
        while (*p == ' ' || *p == '\t')
            p++;
        if (*p == '\n' || *p == '\r' || *p == '\0' || *p == '#')
            continue;
        char *end;
        errno = 0;
        double v = strtod(p, &end);
        while (*end == ' ' || *end == '\t' || *end == '\r' || *end == '\n')
            end++;
        if (end == p || *end != '\0' || errno == ERANGE) {
            fprintf(stderr, "compensate: line %lu: expected one number\n", lineno);
            hystcomp_operator_free(inverse);
            return 1;
        }
        /* The real-time part: one call per sample, no allocation. */
        double u = hystcomp_operator_step(inverse, v);
        printf("%.17g\n", u);
    }
    int status = 0;
    if (ferror(in)) {
        fprintf(stderr, "compensate: read error\n");
        status = 1;
    }
    if (in != stdin)
        fclose(in);
    hystcomp_operator_free(inverse);
    return status;
}
