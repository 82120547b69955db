/* A multi-input model from C: load a model file, step it vector by vector on
 * the input rows read from stdin (m numbers a line), print the output rows (p
 * numbers a line), then check that one block call gives the same outputs and
 * that the scalar step refuses the model. Exit 0 when all holds. */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "hystcomp.h"

#define MAX_ROWS 4096

static int fail(const char *what) {
    fprintf(stderr, "%s: %s: %s\n", what, hystcomp_last_error_parameter(),
            hystcomp_last_error_message());
    return 1;
}

int main(int argc, char **argv) {
    hystcomp_operator *op = NULL;
    if (argc != 2) {
        fprintf(stderr, "usage: mimo_step MODEL.json < inputs\n");
        return 2;
    }
    if (hystcomp_operator_load_path(argv[1], &op) != HYSTCOMP_RESULT_OK) {
        return fail("load");
    }
    size_t m = hystcomp_operator_inputs(op), p = hystcomp_operator_outputs(op);
    double *u = malloc(sizeof(double) * m * MAX_ROWS);
    double *y = malloc(sizeof(double) * p * MAX_ROWS);
    double *block = malloc(sizeof(double) * p * MAX_ROWS);
    size_t n = 0;
    while (n < MAX_ROWS && scanf("%lf", &u[n * m]) == 1) {
        for (size_t i = 1; i < m; i++) {
            if (scanf("%lf", &u[n * m + i]) != 1) {
                fprintf(stderr, "a short input row\n");
                return 2;
            }
        }
        n++;
    }
    for (size_t k = 0; k < n; k++) {
        if (hystcomp_operator_step_vec(op, &u[k * m], m, &y[k * p], p) != HYSTCOMP_RESULT_OK) {
            return fail("step_vec");
        }
        for (size_t j = 0; j < p; j++) {
            printf(j + 1 < p ? "%.17g " : "%.17g\n", y[k * p + j]);
        }
    }
    if (hystcomp_operator_reset(op) != HYSTCOMP_RESULT_OK ||
        hystcomp_operator_block_vec(op, u, block, n) != HYSTCOMP_RESULT_OK) {
        return fail("block_vec");
    }
    if (memcmp(block, y, sizeof(double) * p * n) != 0) {
        fprintf(stderr, "the block differs from the steps\n");
        return 1;
    }
    if (m > 1 && (!isnan(hystcomp_operator_step(op, 0.0)) ||
                  strcmp(hystcomp_last_error_parameter(), "operator") != 0)) {
        fprintf(stderr, "the scalar step did not refuse a multi-input model\n");
        return 1;
    }
    free(u);
    free(y);
    free(block);
    hystcomp_operator_free(op);
    return 0;
}
