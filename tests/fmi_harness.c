/* A second, minimal FMI 2.0 co-simulation importer (dlopen or LoadLibrary), outside fmpy. */

/*
 * Usage:
 *   harness SO RESOURCE_URI GUID VR_TAU1 VR_TAU2 VR_Q1 VR_Q2 VR_QD1 VR_QD2 Q1 Q2 T_END DT
 *           [--set VR VALUE]... [--bench N]
 *
 * Without --bench it runs the accuracy case (tau1 = 2 sin(1.3 t), tau2 = 1.5 cos(0.7 t) + 0.3,
 * held over each step) and prints CSV "time,q1,q2,qd1,qd2" on stdout, one row per
 * communication point including t = 0. With --bench N it times N doSteps instead and
 * prints "ns_per_step <value>". Exit status: 0 on success, 1 on an FMU error, 2 on usage.
 * It builds for POSIX (dlopen) and for Windows (LoadLibrary; cross-compiled with MinGW-w64 and
 * run under Wine by the tests, which pass -D__USE_MINGW_ANSI_STDIO=1 so that strtod and
 * printf("%.17g") round as glibc's do).
 */

#if defined(_WIN32)
#include <windows.h>
#else
#define _POSIX_C_SOURCE 200809L
#include <dlfcn.h>
#endif

#include <math.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

/* FMI 2.0 platform types and callbacks, as in fmi2TypesPlatform.h / fmi2FunctionTypes.h. */
typedef void *fmi2Component;
typedef void *fmi2ComponentEnvironment;
typedef unsigned int fmi2ValueReference;
typedef double fmi2Real;
typedef int fmi2Boolean;
typedef char fmi2Char;
typedef const fmi2Char *fmi2String;

#define fmi2True 1
#define fmi2False 0

typedef enum { fmi2OK, fmi2Warning, fmi2Discard, fmi2Error, fmi2Fatal, fmi2Pending } fmi2Status;
typedef enum { fmi2ModelExchange, fmi2CoSimulation } fmi2Type;

typedef void (*fmi2CallbackLogger)(fmi2ComponentEnvironment, fmi2String, fmi2Status,
                                   fmi2String, fmi2String, ...);
typedef void *(*fmi2CallbackAllocateMemory)(size_t, size_t);
typedef void (*fmi2CallbackFreeMemory)(void *);
typedef void (*fmi2StepFinished)(fmi2ComponentEnvironment, fmi2Status);

typedef struct {
    const fmi2CallbackLogger logger;
    const fmi2CallbackAllocateMemory allocateMemory;
    const fmi2CallbackFreeMemory freeMemory;
    const fmi2StepFinished stepFinished;
    const fmi2ComponentEnvironment componentEnvironment;
} fmi2CallbackFunctions;

typedef fmi2Component (*fmi2InstantiateTYPE)(fmi2String, fmi2Type, fmi2String, fmi2String,
                                             const fmi2CallbackFunctions *, fmi2Boolean,
                                             fmi2Boolean);
typedef void (*fmi2FreeInstanceTYPE)(fmi2Component);
typedef fmi2Status (*fmi2SetupExperimentTYPE)(fmi2Component, fmi2Boolean, fmi2Real, fmi2Real,
                                              fmi2Boolean, fmi2Real);
typedef fmi2Status (*fmi2ComponentTYPE)(fmi2Component);
typedef fmi2Status (*fmi2SetRealTYPE)(fmi2Component, const fmi2ValueReference[], size_t,
                                      const fmi2Real[]);
typedef fmi2Status (*fmi2GetRealTYPE)(fmi2Component, const fmi2ValueReference[], size_t,
                                      fmi2Real[]);
typedef fmi2Status (*fmi2DoStepTYPE)(fmi2Component, fmi2Real, fmi2Real, fmi2Boolean);

typedef struct {
    fmi2InstantiateTYPE instantiate;
    fmi2FreeInstanceTYPE free_instance;
    fmi2SetupExperimentTYPE setup_experiment;
    fmi2ComponentTYPE enter_init;
    fmi2ComponentTYPE exit_init;
    fmi2ComponentTYPE terminate;
    fmi2SetRealTYPE set_real;
    fmi2GetRealTYPE get_real;
    fmi2DoStepTYPE do_step;
} Fmi2Api;

#define MAX_SETS 64

typedef struct {
    const char *so_path, *resource_uri, *guid;
    fmi2ValueReference vr_tau[2], vr_out[4];
    double q0[2], t_end, dt;
    fmi2ValueReference set_vr[MAX_SETS];
    double set_value[MAX_SETS];
    int n_set;
    long bench;
} Options;

static void logger(fmi2ComponentEnvironment env, fmi2String instance, fmi2Status status,
                   fmi2String category, fmi2String message, ...)
{
    va_list args;
    (void)env;
    fprintf(stderr, "[%s] %s (status %d): ", instance ? instance : "?",
            category ? category : "", (int)status);
    va_start(args, message);
    vfprintf(stderr, message, args);
    va_end(args);
    fputc('\n', stderr);
}

/* The only platform-specific part: open the library, find a symbol, close it, read a clock. */
#if defined(_WIN32)
typedef HMODULE Library;

static Library open_library(const char *path)
{
    Library lib = LoadLibraryA(path);
    if (lib == NULL) fprintf(stderr, "harness: LoadLibrary failed: error %lu\n", GetLastError());
    return lib;
}

static void close_library(Library lib) { FreeLibrary(lib); }

static int load_symbol(Library lib, const char *name, void *target, size_t size)
{
    FARPROC sym = GetProcAddress(lib, name);
    if (sym == NULL) {
        fprintf(stderr, "harness: missing symbol %s: error %lu\n", name, GetLastError());
        return -1;
    }
    memcpy(target, &sym, size);
    return 0;
}

static double now_ns(void)
{
    LARGE_INTEGER count, frequency;
    QueryPerformanceCounter(&count);
    QueryPerformanceFrequency(&frequency);
    return (double)count.QuadPart * (1e9 / (double)frequency.QuadPart);
}
#else
typedef void *Library;

static Library open_library(const char *path)
{
    Library lib = dlopen(path, RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) fprintf(stderr, "harness: dlopen failed: %s\n", dlerror());
    return lib;
}

static void close_library(Library lib) { dlclose(lib); }

/* ISO C does not convert void* to a function pointer; copying the bytes is the POSIX idiom. */
static int load_symbol(Library lib, const char *name, void *target, size_t size)
{
    void *sym = dlsym(lib, name);
    if (sym == NULL) {
        fprintf(stderr, "harness: missing symbol %s: %s\n", name, dlerror());
        return -1;
    }
    memcpy(target, &sym, size);
    return 0;
}

static double now_ns(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec * 1e9 + (double)ts.tv_nsec;
}
#endif

static int load_api(Library lib, Fmi2Api *api)
{
    int err = 0;
    err |= load_symbol(lib, "fmi2Instantiate", &api->instantiate, sizeof api->instantiate);
    err |= load_symbol(lib, "fmi2FreeInstance", &api->free_instance, sizeof api->free_instance);
    err |= load_symbol(lib, "fmi2SetupExperiment", &api->setup_experiment,
                       sizeof api->setup_experiment);
    err |= load_symbol(lib, "fmi2EnterInitializationMode", &api->enter_init,
                       sizeof api->enter_init);
    err |= load_symbol(lib, "fmi2ExitInitializationMode", &api->exit_init,
                       sizeof api->exit_init);
    err |= load_symbol(lib, "fmi2Terminate", &api->terminate, sizeof api->terminate);
    err |= load_symbol(lib, "fmi2SetReal", &api->set_real, sizeof api->set_real);
    err |= load_symbol(lib, "fmi2GetReal", &api->get_real, sizeof api->get_real);
    err |= load_symbol(lib, "fmi2DoStep", &api->do_step, sizeof api->do_step);
    return err;
}

static int parse_vr(const char *s, fmi2ValueReference *out)
{
    char *end;
    unsigned long v = strtoul(s, &end, 10);
    if (*s == '\0' || *end != '\0') return -1;
    *out = (fmi2ValueReference)v;
    return 0;
}

static int parse_real(const char *s, double *out)
{
    char *end;
    *out = strtod(s, &end);
    return (*s == '\0' || *end != '\0') ? -1 : 0;
}

static int parse_args(int argc, char **argv, Options *o)
{
    int i;
    memset(o, 0, sizeof *o);
    if (argc < 14) return -1;
    o->so_path = argv[1];
    o->resource_uri = argv[2];
    o->guid = argv[3];
    for (i = 0; i < 2; i++)
        if (parse_vr(argv[4 + i], &o->vr_tau[i])) return -1;
    for (i = 0; i < 4; i++)
        if (parse_vr(argv[6 + i], &o->vr_out[i])) return -1;
    if (parse_real(argv[10], &o->q0[0]) || parse_real(argv[11], &o->q0[1]) ||
        parse_real(argv[12], &o->t_end) || parse_real(argv[13], &o->dt) || !(o->dt > 0.0))
        return -1;
    for (i = 14; i < argc; i++) {
        if (strcmp(argv[i], "--set") == 0 && i + 2 < argc && o->n_set < MAX_SETS) {
            if (parse_vr(argv[i + 1], &o->set_vr[o->n_set]) ||
                parse_real(argv[i + 2], &o->set_value[o->n_set]))
                return -1;
            o->n_set++;
            i += 2;
        } else if (strcmp(argv[i], "--bench") == 0 && i + 1 < argc) {
            o->bench = strtol(argv[++i], NULL, 10);
            if (o->bench <= 0) return -1;
        } else {
            return -1;
        }
    }
    return 0;
}

/* Same double arithmetic as reference_plant.accuracy_case_torque, so both see equal bits. */
static void accuracy_torque(double t, double tau[2])
{
    tau[0] = 2.0 * sin(1.3 * t);
    tau[1] = 1.5 * cos(0.7 * t) + 0.3;
}

static int print_row(const Fmi2Api *api, fmi2Component c, const Options *o, double t)
{
    double y[4];
    if (api->get_real(c, o->vr_out, 4, y) > fmi2Warning) return -1;
    printf("%.17g,%.17g,%.17g,%.17g,%.17g\n", t, y[0], y[1], y[2], y[3]);
    return 0;
}

static int run(const Fmi2Api *api, fmi2Component c, const Options *o)
{
    long k, n = o->bench ? o->bench : (long)floor(o->t_end / o->dt + 0.5);
    double tau[2], t0 = 0.0;
    fmi2ValueReference vr_q[2];
    int i;

    vr_q[0] = o->vr_out[0];
    vr_q[1] = o->vr_out[1];
    /* The order fmpy uses: start values after setupExperiment, before initialization. */
    if (api->setup_experiment(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return -1;
    for (i = 0; i < o->n_set; i++)
        if (api->set_real(c, &o->set_vr[i], 1, &o->set_value[i]) > fmi2Warning) return -1;
    if (api->set_real(c, vr_q, 2, o->q0) > fmi2Warning) return -1;
    if (api->enter_init(c) > fmi2Warning) return -1;
    if (api->exit_init(c) > fmi2Warning) return -1;
    if (!o->bench) {
        printf("time,q1,q2,qd1,qd2\n");
        if (print_row(api, c, o, 0.0)) return -1;
    }
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        double t = (double)k * o->dt;
        accuracy_torque(t, tau);
        if (api->set_real(c, o->vr_tau, 2, tau) > fmi2Warning) return -1;
        if (api->do_step(c, t, o->dt, fmi2True) > fmi2Warning) {
            fprintf(stderr, "harness: doStep failed at t = %.17g\n", t);
            return -1;
        }
        if (!o->bench && print_row(api, c, o, (double)(k + 1) * o->dt)) return -1;
    }
    if (o->bench) printf("ns_per_step %.3f\n", (now_ns() - t0) / (double)n);
    return 0;
}

int main(int argc, char **argv)
{
    Options o;
    Fmi2Api api;
    Library lib;
    fmi2Component c;
    int rc;
    const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};

    if (parse_args(argc, argv, &o)) {
        fprintf(stderr, "usage: %s SO RESOURCE_URI GUID VR_TAU1 VR_TAU2 VR_Q1 VR_Q2 VR_QD1 "
                        "VR_QD2 Q1 Q2 T_END DT [--set VR VALUE]... [--bench N]\n", argv[0]);
        return 2;
    }
    lib = open_library(o.so_path);
    if (lib == NULL) return 1;
    if (load_api(lib, &api)) {
        close_library(lib);
        return 1;
    }
    c = api.instantiate("harness", fmi2CoSimulation, o.guid, o.resource_uri, &callbacks,
                        fmi2False, fmi2False);
    if (c == NULL) {
        fprintf(stderr, "harness: fmi2Instantiate returned NULL\n");
        close_library(lib);
        return 1;
    }
    rc = run(&api, c, &o) ? 1 : 0;
    /* After fmi2Error the standard allows only fmi2FreeInstance (or reset), not terminate. */
    if (rc == 0 && api.terminate(c) > fmi2Warning) rc = 1;
    api.free_instance(c);
    fflush(stdout);
    close_library(lib);
    return rc;
}
