/* A host in C driving sloshgen through its C ABI (eom-ffi/tests/c_host.rs compiles and runs
 * it, and checks its numbers against the Rust API). Usage: driver SCENARIO.json
 * Prints, one per line: "state <i> <value>", "load <i> <value>", "share <i> <value>",
 * "derivative <i> <value>", "effload <i> <value>", then "errors ok" once every misuse has been
 * answered with its status and a message. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "slosh.h"

static char *slurp(const char *path) {
    FILE *f = fopen(path, "rb");
    if (!f) return NULL;
    fseek(f, 0, SEEK_END);
    long n = ftell(f);
    fseek(f, 0, SEEK_SET);
    char *text = malloc((size_t)n + 1);
    if (fread(text, 1, (size_t)n, f) != (size_t)n) { fclose(f); free(text); return NULL; }
    text[n] = '\0';
    fclose(f);
    return text;
}

#define CHECK(cond, what) do { if (!(cond)) { fprintf(stderr, "FAILED: %s (%s)\n", what, \
    slosh_last_error() ? slosh_last_error() : "no message"); return 1; } } while (0)

int main(int argc, char **argv) {
    if (argc < 2) return 2;
    char *doc = slurp(argv[1]);
    CHECK(doc != NULL, "read the scenario");

    /* The whole lander, stepped 1 s in 50 steps of 20 ms. */
    SloshModel *model = slosh_model_new(doc);
    CHECK(model != NULL, "slosh_model_new");
    size_t n = slosh_model_state_len(model), modes = slosh_model_modes(model);
    CHECK(n == 13 + 8 * modes, "state length");
    for (int k = 0; k < 50; k++) CHECK(slosh_model_step(model, 0.02) == SLOSH_OK, "step");
    double *x = malloc(n * sizeof(double));
    CHECK(slosh_model_state(model, x, n) == SLOSH_OK, "state");
    for (size_t i = 0; i < n; i++) printf("state %zu %.17g\n", i, x[i]);
    double *loads = malloc(6 * modes * sizeof(double));
    CHECK(slosh_model_loads(model, loads, 6 * modes) == SLOSH_OK, "loads");
    for (size_t i = 0; i < 6 * modes; i++) printf("load %zu %.17g\n", i, loads[i]);

    /* The effector: the implicit form at a given instant. */
    SloshEffector *e = slosh_effector_new(doc);
    CHECK(e != NULL, "slosh_effector_new");
    size_t m = slosh_effector_state_len(e);
    double *s0 = malloc(m * sizeof(double)), *dx = malloc(m * sizeof(double));
    CHECK(slosh_effector_initial_state(e, s0, m) == SLOSH_OK, "initial state");
    double omega[3] = {0.01, -0.02, 0.03}, g[3] = {0.2, 0.0, -1.6}, cg[3] = {0.0, -0.0385, -0.0165};
    double S[36] = {0}, F[6] = {0}, u[6] = {1.5, 0.01, -0.02, 0.001, 0.002, -0.001};
    CHECK(slosh_effector_condense(e, omega, g, cg, s0, m, S, F) == SLOSH_OK, "condense");
    for (int i = 0; i < 36; i++) printf("share %d %.17g\n", i, S[i]);
    for (int i = 0; i < 6; i++) printf("share %d %.17g\n", 36 + i, F[i]);
    CHECK(slosh_effector_derivative(e, u, dx, m) == SLOSH_OK, "derivative");
    for (size_t i = 0; i < m; i++) printf("derivative %zu %.17g\n", i, dx[i]);
    CHECK(slosh_effector_loads(e, u, loads, 6 * modes) == SLOSH_OK, "effector loads");
    for (size_t i = 0; i < 6 * modes; i++) printf("effload %zu %.17g\n", i, loads[i]);

    /* Misuse: every one a status and a message, nothing undefined. */
    CHECK(slosh_model_new(NULL) == NULL && strstr(slosh_last_error(), "null"), "null document");
    CHECK(slosh_model_new("{\"gravity\": 1}") == NULL, "bad document");
    CHECK(strstr(slosh_last_error(), "gravity") != NULL, "the bad field is named");
    CHECK(slosh_model_step(model, -1.0) == SLOSH_ERROR, "negative step");
    CHECK(slosh_model_step(NULL, 0.1) == SLOSH_NULL, "null model");
    CHECK(slosh_model_state(model, x, n - 1) == SLOSH_LENGTH, "short array");
    CHECK(slosh_model_state(model, NULL, n) == SLOSH_NULL, "null array");
    double bad[3] = {0.0, 1.0 / 0.0, 0.0};
    CHECK(slosh_model_set_inputs(model, 0.0, bad) == SLOSH_ERROR, "non-finite torque");
    CHECK(strstr(slosh_last_error(), "torque[1]") != NULL, "the bad entry is named");
    CHECK(slosh_effector_condense(e, omega, g, NULL, s0, m, S, F) == SLOSH_NULL, "null cg");
    CHECK(slosh_model_time(NULL) != slosh_model_time(NULL), "NaN time of a null model");
    printf("errors ok\n");

    slosh_effector_free(e);
    slosh_model_free(model);
    slosh_model_free(NULL);
    free(x); free(loads); free(s0); free(dx); free(doc);
    return 0;
}
