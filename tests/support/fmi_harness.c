/* A second, minimal FMI 2.0 / 3.0 co-simulation importer (dlopen or LoadLibrary), not fmpy. */

/*
 * Usage:
 *   harness SO RESOURCE_URI GUID VR_TAU1 VR_TAU2 VR_Q1 VR_Q2 VR_QD1 VR_QD2 Q1 Q2 T_END DT
 *           [--set VR VALUE]... [--bench N] [--torques FILE] [--fmi3]
 *
 * With --fmi3 the library is an FMI 3.0 FMU: GUID is its instantiationToken and RESOURCE_URI
 * its resource path. The call sequence is each version's own, the numbers the same.
 * Without --bench it runs the accuracy case (tau1 = 2 sin(1.3 t), tau2 = 1.5 cos(0.7 t) + 0.3,
 * held over each step) and prints CSV "time,q1,q2,qd1,qd2" on stdout, one row per
 * communication point including t = 0. With --bench N it times N doSteps instead and
 * prints "ns_per_step <value>". With --torques FILE (two numbers a line, one line a step)
 * the steps hold those torques instead of the accuracy case's, as many as the file has
 * lines (a benchmark then times the FMU along a run of a real controller). Exit status: 0 on success, 1 on an FMU error, 2 on usage.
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
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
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

/* FMI 3.0 types and the functions used, as in fmi3PlatformTypes.h / fmi3FunctionTypes.h. */
typedef void *fmi3Instance;
typedef uint32_t fmi3ValueReference;
typedef enum { fmi3OK, fmi3Warning, fmi3Discard, fmi3Error, fmi3Fatal } fmi3Status;

typedef void (*fmi3LogMessageCallback)(void *, fmi3Status, const char *, const char *);
typedef void (*fmi3IntermediateUpdateCallback)(void *, double, bool, bool, bool, bool, bool *,
                                               double *);
typedef fmi3Instance (*fmi3InstantiateCoSimulationTYPE)(
    const char *, const char *, const char *, bool, bool, bool, bool,
    const fmi3ValueReference[], size_t, void *, fmi3LogMessageCallback,
    fmi3IntermediateUpdateCallback);
typedef void (*fmi3FreeInstanceTYPE)(fmi3Instance);
typedef fmi3Status (*fmi3EnterInitializationModeTYPE)(fmi3Instance, bool, double, double, bool,
                                                      double);
typedef fmi3Status (*fmi3InstanceTYPE)(fmi3Instance);
typedef fmi3Status (*fmi3SetFloat64TYPE)(fmi3Instance, const fmi3ValueReference[], size_t,
                                         const double[], size_t);
typedef fmi3Status (*fmi3GetFloat64TYPE)(fmi3Instance, const fmi3ValueReference[], size_t,
                                         double[], size_t);
typedef fmi3Status (*fmi3DoStepTYPE)(fmi3Instance, double, double, bool, bool *, bool *, bool *,
                                     double *);

typedef struct {
    fmi3InstantiateCoSimulationTYPE instantiate;
    fmi3FreeInstanceTYPE free_instance;
    fmi3EnterInitializationModeTYPE enter_init;
    fmi3InstanceTYPE exit_init;
    fmi3InstanceTYPE terminate;
    fmi3SetFloat64TYPE set_float64;
    fmi3GetFloat64TYPE get_float64;
    fmi3DoStepTYPE do_step;
} Fmi3Api;

/* One loaded FMU of either version; the fmu_* functions below hide which. */
typedef struct {
    int version;
    Fmi2Api v2;
    Fmi3Api v3;
    void *instance;
} Fmu;

#define MAX_SETS 64
#define MAX_VRS 4 /* the most value references one call of this harness passes */

typedef struct {
    const char *so_path, *resource_uri, *guid;
    unsigned int vr_tau[2], vr_out[4];
    double q0[2], t_end, dt;
    unsigned int set_vr[MAX_SETS];
    double set_value[MAX_SETS];
    int n_set;
    long bench;
    int fmi3;
    double *torques; /* --torques: two a step, or NULL */
    long n_torques;
} Options;

static void logger3(void *env, fmi3Status status, const char *category, const char *message)
{
    (void)env;
    fprintf(stderr, "[harness] %s (status %d): %s\n", category ? category : "", (int)status,
            message ? message : "");
}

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

static int load_api2(Library lib, Fmi2Api *api)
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

static int load_api3(Library lib, Fmi3Api *api)
{
    int err = 0;
    err |= load_symbol(lib, "fmi3InstantiateCoSimulation", &api->instantiate,
                       sizeof api->instantiate);
    err |= load_symbol(lib, "fmi3FreeInstance", &api->free_instance, sizeof api->free_instance);
    err |= load_symbol(lib, "fmi3EnterInitializationMode", &api->enter_init,
                       sizeof api->enter_init);
    err |= load_symbol(lib, "fmi3ExitInitializationMode", &api->exit_init,
                       sizeof api->exit_init);
    err |= load_symbol(lib, "fmi3Terminate", &api->terminate, sizeof api->terminate);
    err |= load_symbol(lib, "fmi3SetFloat64", &api->set_float64, sizeof api->set_float64);
    err |= load_symbol(lib, "fmi3GetFloat64", &api->get_float64, sizeof api->get_float64);
    err |= load_symbol(lib, "fmi3DoStep", &api->do_step, sizeof api->do_step);
    return err;
}

/* Each returns 0 on success; a status above Warning is a failure in both versions. */

static int fmu_instantiate(Fmu *f, const Options *o)
{
    static const fmi2CallbackFunctions callbacks = {logger, calloc, free, NULL, NULL};
    if (f->version == 3)
        f->instance = f->v3.instantiate("harness", o->guid, o->resource_uri, false, false, false,
                                        false, NULL, 0, NULL, logger3, NULL);
    else
        f->instance = f->v2.instantiate("harness", fmi2CoSimulation, o->guid, o->resource_uri,
                                        &callbacks, fmi2False, fmi2False);
    return f->instance == NULL;
}

static int fmu_set(const Fmu *f, const unsigned int vr[], size_t n, const double value[])
{
    fmi3ValueReference vr3[MAX_VRS];
    size_t i;
    if (f->version == 2) return f->v2.set_real(f->instance, vr, n, value) > fmi2Warning;
    for (i = 0; i < n; i++) vr3[i] = vr[i];
    return f->v3.set_float64(f->instance, vr3, n, value, n) > fmi3Warning;
}

static int fmu_get(const Fmu *f, const unsigned int vr[], size_t n, double value[])
{
    fmi3ValueReference vr3[MAX_VRS];
    size_t i;
    if (f->version == 2) return f->v2.get_real(f->instance, vr, n, value) > fmi2Warning;
    for (i = 0; i < n; i++) vr3[i] = vr[i];
    return f->v3.get_float64(f->instance, vr3, n, value, n) > fmi3Warning;
}

/* FMI 2.0 sets start values after setupExperiment (the order fmpy uses), FMI 3.0 before
 * fmi3EnterInitializationMode, which takes the start time. */
static int fmu_before_start_values(const Fmu *f)
{
    if (f->version == 3) return 0;
    return f->v2.setup_experiment(f->instance, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning;
}

static int fmu_initialize(const Fmu *f)
{
    if (f->version == 3)
        return f->v3.enter_init(f->instance, false, 0.0, 0.0, false, 0.0) > fmi3Warning ||
               f->v3.exit_init(f->instance) > fmi3Warning;
    return f->v2.enter_init(f->instance) > fmi2Warning ||
           f->v2.exit_init(f->instance) > fmi2Warning;
}

static int fmu_do_step(const Fmu *f, double t, double h)
{
    bool event = false, terminate = false, early = false;
    double reached = 0.0;
    if (f->version == 2) return f->v2.do_step(f->instance, t, h, fmi2True) > fmi2Warning;
    return f->v3.do_step(f->instance, t, h, true, &event, &terminate, &early, &reached) >
               fmi3Warning ||
           event || terminate || early;
}

static int fmu_terminate(const Fmu *f)
{
    return f->version == 3 ? f->v3.terminate(f->instance) > fmi3Warning
                           : f->v2.terminate(f->instance) > fmi2Warning;
}

static void fmu_free(const Fmu *f)
{
    if (f->version == 3)
        f->v3.free_instance(f->instance);
    else
        f->v2.free_instance(f->instance);
}

static int parse_vr(const char *s, unsigned int *out)
{
    char *end;
    unsigned long v = strtoul(s, &end, 10);
    if (*s == '\0' || *end != '\0') return -1;
    *out = (unsigned int)v;
    return 0;
}

static int parse_real(const char *s, double *out)
{
    char *end;
    *out = strtod(s, &end);
    return (*s == '\0' || *end != '\0') ? -1 : 0;
}

/* Read FILE's torque pairs into o->torques (grown as needed); -1 on a bad file. */
static int read_torques(const char *path, Options *o)
{
    FILE *in = fopen(path, "r");
    long capacity = 0;
    double pair[2];
    if (in == NULL) return -1;
    while (fscanf(in, "%lf %lf", &pair[0], &pair[1]) == 2) {
        if (o->n_torques == capacity) {
            double *grown;
            capacity = capacity ? 2 * capacity : 1024;
            grown = realloc(o->torques, (size_t)capacity * 2 * sizeof *grown);
            if (grown == NULL) {
                fclose(in);
                return -1;
            }
            o->torques = grown;
        }
        o->torques[2 * o->n_torques] = pair[0];
        o->torques[2 * o->n_torques + 1] = pair[1];
        o->n_torques++;
    }
    fclose(in);
    return o->n_torques > 0 ? 0 : -1;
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
        } else if (strcmp(argv[i], "--fmi3") == 0) {
            o->fmi3 = 1;
        } else if (strcmp(argv[i], "--torques") == 0 && i + 1 < argc) {
            if (read_torques(argv[++i], o)) return -1;
        } else {
            return -1;
        }
    }
    return 0;
}

/* Same double arithmetic as references.reference_plant.accuracy_case_torque, so both see equal bits. */
static void accuracy_torque(double t, double tau[2])
{
    tau[0] = 2.0 * sin(1.3 * t);
    tau[1] = 1.5 * cos(0.7 * t) + 0.3;
}

static int print_row(const Fmu *f, const Options *o, double t)
{
    double y[4];
    if (fmu_get(f, o->vr_out, 4, y)) return -1;
    printf("%.17g,%.17g,%.17g,%.17g,%.17g\n", t, y[0], y[1], y[2], y[3]);
    return 0;
}

static int run(const Fmu *f, const Options *o)
{
    long k, n = o->bench ? o->bench : (long)floor(o->t_end / o->dt + 0.5);
    if (o->torques != NULL && n > o->n_torques) n = o->n_torques;
    double tau[2], t0 = 0.0;
    int i;

    if (fmu_before_start_values(f)) return -1;
    for (i = 0; i < o->n_set; i++)
        if (fmu_set(f, &o->set_vr[i], 1, &o->set_value[i])) return -1;
    if (fmu_set(f, o->vr_out, 2, o->q0)) return -1; /* q1, q2 */
    if (fmu_initialize(f)) return -1;
    if (!o->bench) {
        printf("time,q1,q2,qd1,qd2\n");
        if (print_row(f, o, 0.0)) return -1;
    }
    t0 = now_ns();
    for (k = 0; k < n; k++) {
        double t = (double)k * o->dt;
        if (o->torques != NULL) {
            tau[0] = o->torques[2 * k];
            tau[1] = o->torques[2 * k + 1];
        } else {
            accuracy_torque(t, tau);
        }
        if (fmu_set(f, o->vr_tau, 2, tau)) return -1;
        if (fmu_do_step(f, t, o->dt)) {
            fprintf(stderr, "harness: doStep failed at t = %.17g\n", t);
            return -1;
        }
        if (!o->bench && print_row(f, o, (double)(k + 1) * o->dt)) return -1;
    }
    if (o->bench) printf("ns_per_step %.3f\n", (now_ns() - t0) / (double)n);
    return 0;
}

int main(int argc, char **argv)
{
    Options o;
    Fmu f;
    Library lib;
    int rc;

    if (parse_args(argc, argv, &o)) {
        fprintf(stderr, "usage: %s SO RESOURCE_URI GUID VR_TAU1 VR_TAU2 VR_Q1 VR_Q2 VR_QD1 "
                        "VR_QD2 Q1 Q2 T_END DT [--set VR VALUE]... [--bench N] [--torques FILE] "
                        "[--fmi3]\n",
                argv[0]);
        return 2;
    }
    memset(&f, 0, sizeof f);
    f.version = o.fmi3 ? 3 : 2;
    lib = open_library(o.so_path);
    if (lib == NULL) return 1;
    if (f.version == 3 ? load_api3(lib, &f.v3) : load_api2(lib, &f.v2)) {
        close_library(lib);
        return 1;
    }
    if (fmu_instantiate(&f, &o)) {
        fprintf(stderr, "harness: instantiating the FMU returned NULL\n");
        close_library(lib);
        return 1;
    }
    rc = run(&f, &o) ? 1 : 0;
    /* After an error both standards allow only freeing (or reset), not terminate. */
    if (rc == 0 && fmu_terminate(&f)) rc = 1;
    fmu_free(&f);
    fflush(stdout);
    close_library(lib);
    free(o.torques);
    return rc;
}
