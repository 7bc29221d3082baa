/*
 * A minimal FMI 2.0 / 3.0 Co-Simulation importer for the tests: loads the controller's shared library (LoadLibrary on
 * Windows, dlopen elsewhere), sets parameters, replays a recorded input sequence and writes the outputs.
 * Compiled with mingw-w64 and run under Wine it tests the shipped Windows binaries (tests/test_fmu_win64.py).
 *
 * usage: fmu_host LIBRARY REPLAY_IN OUTPUTS_OUT [REPLAY_IN OUTPUTS_OUT ...] (each pair one fresh instance, in order; one
 * process for many replays, as Wine's start-up is slow)
 * REPLAY_IN (little-endian, written by tests/test_fmu_win64.py): u32 fmi_version, char token[128], u32 n_params, each
 * {u32 type (0 Float64/Real, 1 Int32/Integer, 2 Boolean), u32 vr, u32 count, double values[count]}, u32 n_in_vr,
 * u32 in_vr[], u32 n_in_values, u32 n_out_vr, u32 out_vr[], u32 n_out_values, u32 n_steps, double t0, double H,
 * double inputs[n_steps][n_in_values]. Per step k: set the inputs, get the outputs, doStep(t0 + k H, H) (the chained time
 * t += H). OUTPUTS_OUT: double outputs[n_steps][n_out_values]. Exit status 0 only if every call returned OK or Warning.
 */
#include <stdarg.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#ifdef _WIN32
#include <windows.h>
#define LOAD(path) ((void *)LoadLibraryA(path))
#define SYMBOL(lib, name) ((void *)GetProcAddress((HMODULE)(lib), name))
#else
#include <dlfcn.h>
#define LOAD(path) dlopen(path, RTLD_NOW | RTLD_LOCAL)
#define SYMBOL(lib, name) dlsym(lib, name)
#endif

#include "fmi2Functions.h"
#include "fmi3Functions.h"

static void die(const char *what) {
    fprintf(stderr, "fmu_host: %s\n", what);
    exit(2);
}

static uint32_t u32(FILE *f) {
    uint32_t x;
    if (fread(&x, sizeof x, 1, f) != 1) die("truncated input file");
    return x;
}

static void doubles(FILE *f, double *x, size_t n) {
    if (n > 0 && fread(x, sizeof(double), n, f) != n) die("truncated input file");
}

static void *symbol(void *lib, const char *name) {
    void *p = SYMBOL(lib, name);
    if (p == NULL) {
        fprintf(stderr, "fmu_host: %s is not exported\n", name);
        exit(2);
    }
    return p;
}

static void check(int status, const char *what) {
    if (status > 1) { /* above Warning */
        fprintf(stderr, "fmu_host: %s returned status %d\n", what, status);
        exit(1);
    }
}

static void logger2(fmi2ComponentEnvironment env, fmi2String name, fmi2Status status, fmi2String category, fmi2String message, ...) {
    va_list args;
    (void)env;
    va_start(args, message);
    fprintf(stderr, "[%s %d %s] ", name, (int)status, category);
    vfprintf(stderr, message, args);
    fprintf(stderr, "\n");
    va_end(args);
}

static void logger3(fmi3InstanceEnvironment env, fmi3Status status, fmi3String category, fmi3String message) {
    (void)env;
    fprintf(stderr, "[%d %s] %s\n", (int)status, category, message);
}

typedef struct {
    uint32_t type, vr, count;
    double *values;
} Param;

/* Replay one REPLAY_IN file through a fresh instance of lib into OUTPUTS_OUT. */
static void replay(void *lib, const char *in_path, const char *out_path) {
    FILE *in, *out;
    uint32_t version, n_params, n_in_vr, n_in, n_out_vr, n_out, n_steps, i, j;
    char token[129];
    Param *params;
    uint32_t *in_vr, *out_vr;
    double t0, H, *u, *y;
    in = fopen(in_path, "rb");
    if (in == NULL) die("cannot open the input file");
    version = u32(in);
    if (fread(token, 1, 128, in) != 128) die("truncated input file");
    token[128] = '\0';
    n_params = u32(in);
    params = (Param *)calloc(n_params + 1, sizeof(Param));
    for (i = 0; i < n_params; i++) {
        params[i].type = u32(in);
        params[i].vr = u32(in);
        params[i].count = u32(in);
        params[i].values = (double *)calloc(params[i].count + 1, sizeof(double));
        doubles(in, params[i].values, params[i].count);
    }
    n_in_vr = u32(in);
    in_vr = (uint32_t *)calloc(n_in_vr + 1, sizeof(uint32_t));
    for (i = 0; i < n_in_vr; i++) in_vr[i] = u32(in);
    n_in = u32(in);
    n_out_vr = u32(in);
    out_vr = (uint32_t *)calloc(n_out_vr + 1, sizeof(uint32_t));
    for (i = 0; i < n_out_vr; i++) out_vr[i] = u32(in);
    n_out = u32(in);
    n_steps = u32(in);
    doubles(in, &t0, 1);
    doubles(in, &H, 1);
    u = (double *)calloc((size_t)n_in + 1, sizeof(double));
    y = (double *)calloc((size_t)n_out + 1, sizeof(double));
    out = fopen(out_path, "wb");
    if (out == NULL) die("cannot open the output file");

    if (version == 2) {
        fmi2CallbackFunctions cb = {logger2, calloc, free, NULL, NULL};
        fmi2Component c = ((fmi2InstantiateTYPE *)symbol(lib, "fmi2Instantiate"))("host", fmi2CoSimulation, token, NULL, &cb, fmi2False, fmi2False);
        fmi2SetRealTYPE *set_real = (fmi2SetRealTYPE *)symbol(lib, "fmi2SetReal");
        fmi2GetRealTYPE *get_real = (fmi2GetRealTYPE *)symbol(lib, "fmi2GetReal");
        fmi2DoStepTYPE *do_step = (fmi2DoStepTYPE *)symbol(lib, "fmi2DoStep");
        fmi2SetIntegerTYPE *set_int = (fmi2SetIntegerTYPE *)symbol(lib, "fmi2SetInteger");
        fmi2SetBooleanTYPE *set_bool = (fmi2SetBooleanTYPE *)symbol(lib, "fmi2SetBoolean");
        double t = t0;
        if (c == NULL) die("fmi2Instantiate failed");
        check(((fmi2SetupExperimentTYPE *)symbol(lib, "fmi2SetupExperiment"))(c, fmi2False, 0.0, t0, fmi2False, 0.0), "fmi2SetupExperiment");
        for (i = 0; i < n_params; i++) {
            const fmi2ValueReference vr = params[i].vr;
            if (params[i].type == 0) {
                check(set_real(c, &vr, 1, params[i].values), "fmi2SetReal(parameter)");
            } else if (params[i].type == 1) {
                const fmi2Integer n = (fmi2Integer)params[i].values[0];
                check(set_int(c, &vr, 1, &n), "fmi2SetInteger(parameter)");
            } else {
                const fmi2Boolean b = params[i].values[0] != 0.0;
                check(set_bool(c, &vr, 1, &b), "fmi2SetBoolean(parameter)");
            }
        }
        check(((fmi2EnterInitializationModeTYPE *)symbol(lib, "fmi2EnterInitializationMode"))(c), "fmi2EnterInitializationMode");
        check(((fmi2ExitInitializationModeTYPE *)symbol(lib, "fmi2ExitInitializationMode"))(c), "fmi2ExitInitializationMode");
        for (j = 0; j < n_steps; j++) {
            doubles(in, u, n_in);
            check(set_real(c, in_vr, n_in_vr, u), "fmi2SetReal(inputs)");
            check(get_real(c, out_vr, n_out_vr, y), "fmi2GetReal(outputs)");
            if (fwrite(y, sizeof(double), n_out, out) != n_out) die("cannot write the outputs");
            check(do_step(c, t, H, fmi2True), "fmi2DoStep");
            t += H;
        }
        ((fmi2FreeInstanceTYPE *)symbol(lib, "fmi2FreeInstance"))(c);
    } else if (version == 3) {
        fmi3Instance c = ((fmi3InstantiateCoSimulationTYPE *)symbol(lib, "fmi3InstantiateCoSimulation"))(
            "host", token, NULL, false, false, false, false, NULL, 0, NULL, logger3, NULL);
        fmi3SetFloat64TYPE *set_float = (fmi3SetFloat64TYPE *)symbol(lib, "fmi3SetFloat64");
        fmi3GetFloat64TYPE *get_float = (fmi3GetFloat64TYPE *)symbol(lib, "fmi3GetFloat64");
        fmi3DoStepTYPE *do_step = (fmi3DoStepTYPE *)symbol(lib, "fmi3DoStep");
        fmi3SetInt32TYPE *set_int = (fmi3SetInt32TYPE *)symbol(lib, "fmi3SetInt32");
        fmi3SetBooleanTYPE *set_bool = (fmi3SetBooleanTYPE *)symbol(lib, "fmi3SetBoolean");
        double t = t0, last;
        bool event, terminate, early;
        if (c == NULL) die("fmi3InstantiateCoSimulation failed");
        for (i = 0; i < n_params; i++) {
            const fmi3ValueReference vr = params[i].vr;
            uint32_t k;
            if (params[i].type == 0) {
                check(set_float(c, &vr, 1, params[i].values, params[i].count), "fmi3SetFloat64(parameter)");
            } else if (params[i].type == 1) {
                fmi3Int32 n[64];
                for (k = 0; k < params[i].count && k < 64; k++) n[k] = (fmi3Int32)params[i].values[k];
                check(set_int(c, &vr, 1, n, params[i].count), "fmi3SetInt32(parameter)");
            } else {
                fmi3Boolean b[64];
                for (k = 0; k < params[i].count && k < 64; k++) b[k] = params[i].values[k] != 0.0;
                check(set_bool(c, &vr, 1, b, params[i].count), "fmi3SetBoolean(parameter)");
            }
        }
        check(((fmi3EnterInitializationModeTYPE *)symbol(lib, "fmi3EnterInitializationMode"))(c, false, 0.0, t0, false, 0.0),
              "fmi3EnterInitializationMode");
        check(((fmi3ExitInitializationModeTYPE *)symbol(lib, "fmi3ExitInitializationMode"))(c), "fmi3ExitInitializationMode");
        for (j = 0; j < n_steps; j++) {
            doubles(in, u, n_in);
            check(set_float(c, in_vr, n_in_vr, u, n_in), "fmi3SetFloat64(inputs)");
            check(get_float(c, out_vr, n_out_vr, y, n_out), "fmi3GetFloat64(outputs)");
            if (fwrite(y, sizeof(double), n_out, out) != n_out) die("cannot write the outputs");
            check(do_step(c, t, H, true, &event, &terminate, &early, &last), "fmi3DoStep");
            t += H;
        }
        ((fmi3FreeInstanceTYPE *)symbol(lib, "fmi3FreeInstance"))(c);
    } else {
        die("fmi_version must be 2 or 3");
    }
    fclose(out);
    fclose(in);
    for (i = 0; i < n_params; i++) free(params[i].values);
    free(params);
    free(in_vr);
    free(out_vr);
    free(u);
    free(y);
}

int main(int argc, char **argv) {
    void *lib;
    int a;
    if (argc < 4 || argc % 2 != 0) die("usage: fmu_host LIBRARY REPLAY_IN OUTPUTS_OUT [REPLAY_IN OUTPUTS_OUT ...]");
    lib = LOAD(argv[1]);
    if (lib == NULL) die("cannot load the library");
    for (a = 2; a + 1 < argc; a += 2) replay(lib, argv[a], argv[a + 1]);
    return 0;
}
