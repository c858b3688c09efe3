/* Repeats the whole life of FMU instances (dlopen, no fmpy), for memory checkers such as valgrind. */

/*
 * Usage: cycles SO RESOURCE_URI GUID N
 *
 * Runs N cycles. Each instantiates the FMU (co-simulation and model exchange in turn),
 * initialises it at q = (0.3, -0.5), steps it (doStep, or explicit Euler through the
 * model-exchange calls with an event iteration), takes an FMU state, steps on, restores
 * it, serializes and deserializes it, restores that copy, checks that both restores
 * give the same states, has one value rejected (so a message is logged), terminates,
 * resets and frees. Every 10th cycle instead fails its initialisation (M(q) not
 * positive definite at q2 = 3.1 with FP = 300), then resets and runs normally.
 * Prints "cycles N ok" and exits 0, or names the failed call and exits 1 (2: usage).
 */

#define _POSIX_C_SOURCE 200809L

#include <dlfcn.h>
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

typedef void *Component;
typedef void *FmuState;
typedef unsigned int Vr;
typedef enum { OK, WARNING, DISCARD, ERROR, FATAL, PENDING } Status;
enum { MODEL_EXCHANGE, CO_SIMULATION };

typedef struct {
    void (*logger)(void *, const char *, int, const char *, const char *, ...);
    void *(*allocate)(size_t, size_t);
    void (*release)(void *);
    void (*step_finished)(void *, int);
    void *environment;
} Callbacks;

typedef struct {
    int new_discrete_states_needed, terminate, nominals_changed, values_changed;
    int next_event_time_defined;
    double next_event_time;
} EventInfo;

typedef struct {
    Component (*instantiate)(const char *, int, const char *, const char *, const Callbacks *,
                             int, int);
    void (*free_instance)(Component);
    Status (*setup)(Component, int, double, double, int, double);
    Status (*enter_init)(Component);
    Status (*exit_init)(Component);
    Status (*terminate)(Component);
    Status (*reset)(Component);
    Status (*set_real)(Component, const Vr *, size_t, const double *);
    Status (*get_real)(Component, const Vr *, size_t, double *);
    Status (*get_state)(Component, FmuState *);
    Status (*set_state)(Component, FmuState);
    Status (*free_state)(Component, FmuState *);
    Status (*serialized_size)(Component, FmuState, size_t *);
    Status (*serialize)(Component, FmuState, char *, size_t);
    Status (*deserialize)(Component, const char *, size_t, FmuState *);
    Status (*do_step)(Component, double, double, int);
    Status (*new_discrete_states)(Component, EventInfo *);
    Status (*enter_continuous)(Component);
    Status (*completed_step)(Component, int, int *, int *);
    Status (*set_time)(Component, double);
    Status (*set_states)(Component, const double *, size_t);
    Status (*get_derivatives)(Component, double *, size_t);
    Status (*get_indicators)(Component, double *, size_t);
    Status (*get_states)(Component, double *, size_t);
} Api;

static const Vr VR_TAU[2] = {0, 1}, VR_Q[2] = {2, 3}, VR_STATES[4] = {2, 3, 4, 5};
static const Vr VR_FP = 12;
static int messages; /* counted by the logger; the harness is single-threaded */

static void logger(void *env, const char *name, int status, const char *category,
                   const char *message, ...)
{
    (void)env;
    (void)name;
    (void)status;
    (void)category;
    if (message != NULL && message[0] != '\0') messages++;
}

#define FAIL(what)                                                       \
    do {                                                                 \
        fprintf(stderr, "cycles: cycle %d: %s failed\n", cycle, (what)); \
        return -1;                                                       \
    } while (0)
#define CHECK(call, what) \
    if ((call) != OK) FAIL(what)

static int load(void *lib, const char *name, void *target, size_t size)
{
    void *sym = dlsym(lib, name);
    if (sym == NULL) {
        fprintf(stderr, "cycles: missing symbol %s\n", name);
        return -1;
    }
    memcpy(target, &sym, size); /* the POSIX way from void* to a function pointer */
    return 0;
}

#define LOAD(field, name) err |= load(lib, name, &api->field, sizeof api->field)

static int load_api(void *lib, Api *api)
{
    int err = 0;
    LOAD(instantiate, "fmi2Instantiate");
    LOAD(free_instance, "fmi2FreeInstance");
    LOAD(setup, "fmi2SetupExperiment");
    LOAD(enter_init, "fmi2EnterInitializationMode");
    LOAD(exit_init, "fmi2ExitInitializationMode");
    LOAD(terminate, "fmi2Terminate");
    LOAD(reset, "fmi2Reset");
    LOAD(set_real, "fmi2SetReal");
    LOAD(get_real, "fmi2GetReal");
    LOAD(get_state, "fmi2GetFMUstate");
    LOAD(set_state, "fmi2SetFMUstate");
    LOAD(free_state, "fmi2FreeFMUstate");
    LOAD(serialized_size, "fmi2SerializedFMUstateSize");
    LOAD(serialize, "fmi2SerializeFMUstate");
    LOAD(deserialize, "fmi2DeSerializeFMUstate");
    LOAD(do_step, "fmi2DoStep");
    LOAD(new_discrete_states, "fmi2NewDiscreteStates");
    LOAD(enter_continuous, "fmi2EnterContinuousTimeMode");
    LOAD(completed_step, "fmi2CompletedIntegratorStep");
    LOAD(set_time, "fmi2SetTime");
    LOAD(set_states, "fmi2SetContinuousStates");
    LOAD(get_derivatives, "fmi2GetDerivatives");
    LOAD(get_indicators, "fmi2GetEventIndicators");
    LOAD(get_states, "fmi2GetContinuousStates");
    return err;
}

static int initialise(const Api *api, Component c, int cycle, double q2, double fp)
{
    const double q[2] = {0.3, q2};
    CHECK(api->setup(c, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment");
    CHECK(api->set_real(c, VR_Q, 2, q), "fmi2SetReal(q)");
    CHECK(api->set_real(c, &VR_FP, 1, &fp), "fmi2SetReal(FP)");
    CHECK(api->enter_init(c), "fmi2EnterInitializationMode");
    return api->exit_init(c) == OK ? 0 : 1;
}

static int event_iteration(const Api *api, Component c, int cycle)
{
    EventInfo info;
    int k = 0;
    do {
        CHECK(api->new_discrete_states(c, &info), "fmi2NewDiscreteStates");
    } while (info.new_discrete_states_needed && ++k < 10);
    CHECK(api->enter_continuous(c), "fmi2EnterContinuousTimeMode");
    return 0;
}

/* Advance by `steps` steps of 1 ms from *t, with torques that make both joints slide. */
static int advance(const Api *api, Component c, int me, int cycle, double *t, int steps)
{
    for (int k = 0; k < steps; k++, *t += 1e-3) {
        const double tau[2] = {2.0 * sin(1.3 * *t) + 1.5, 1.5 * cos(0.7 * *t) + 0.3};
        CHECK(api->set_real(c, VR_TAU, 2, tau), "fmi2SetReal(tau)");
        if (!me) {
            CHECK(api->do_step(c, *t, 1e-3, 1), "fmi2DoStep");
            continue;
        }
        double x[4], dx[4], z[2];
        int enter = 0, stop = 0;
        CHECK(api->get_states(c, x, 4), "fmi2GetContinuousStates");
        CHECK(api->get_derivatives(c, dx, 4), "fmi2GetDerivatives");
        for (int i = 0; i < 4; i++) x[i] += 1e-3 * dx[i];
        CHECK(api->set_time(c, *t + 1e-3), "fmi2SetTime");
        CHECK(api->set_states(c, x, 4), "fmi2SetContinuousStates");
        CHECK(api->get_indicators(c, z, 2), "fmi2GetEventIndicators");
        CHECK(api->completed_step(c, 1, &enter, &stop), "fmi2CompletedIntegratorStep");
    }
    return 0;
}

/* Take a state, step on, restore it; serialize, deserialize and restore the copy. */
static int states_round_trip(const Api *api, Component c, int me, int cycle, double t)
{
    FmuState saved = NULL, copy = NULL;
    double before[4], after[4], again[4];
    size_t size = 0;
    CHECK(api->get_state(c, &saved), "fmi2GetFMUstate");
    CHECK(api->get_real(c, VR_STATES, 4, before), "fmi2GetReal");
    double t_on = t;
    if (advance(api, c, me, cycle, &t_on, 3)) return -1;
    CHECK(api->set_state(c, saved), "fmi2SetFMUstate");
    CHECK(api->get_real(c, VR_STATES, 4, after), "fmi2GetReal");
    CHECK(api->serialized_size(c, saved, &size), "fmi2SerializedFMUstateSize");
    char *bytes = malloc(size);
    if (bytes == NULL) FAIL("malloc");
    int bad = api->serialize(c, saved, bytes, size) != OK ||
              api->deserialize(c, bytes, size, &copy) != OK || api->set_state(c, copy) != OK ||
              api->get_real(c, VR_STATES, 4, again) != OK;
    free(bytes);
    bad |= api->free_state(c, &saved) != OK || api->free_state(c, &copy) != OK;
    if (bad) FAIL("serialize, deserialize, restore or free of the FMU state");
    if (memcmp(before, after, sizeof before) || memcmp(before, again, sizeof before))
        FAIL("restoring the state (values differ)");
    return 0;
}

static int one_cycle(const Api *api, const char *uri, const char *guid, int cycle)
{
    const Callbacks callbacks = {logger, calloc, free, NULL, NULL};
    const int me = cycle % 2;
    Component c = api->instantiate("cycle", me ? MODEL_EXCHANGE : CO_SIMULATION, guid, uri,
                                   &callbacks, 0, 0);
    if (c == NULL) FAIL("fmi2Instantiate");
    int rc = 0;
    if (cycle % 10 == 0) {
        /* initialisation must fail here; after the reset the instance is as new */
        if (initialise(api, c, cycle, 3.1, 300.0) != 1) rc = -1;
        if (api->reset(c) != OK) rc = -1;
        if (rc) fprintf(stderr, "cycles: cycle %d: the failed initialisation\n", cycle);
    }
    double t = 0.0;
    const double nan_value = NAN;
    if (rc == 0 && initialise(api, c, cycle, -0.5, 1.0) != 0) rc = -1;
    if (rc == 0 && me) rc = event_iteration(api, c, cycle);
    if (rc == 0) rc = advance(api, c, me, cycle, &t, 5);
    if (rc == 0) rc = states_round_trip(api, c, me, cycle, t);
    /* refused with fmi2Discard (the instance goes on) or fmi2Error (it must be reset) */
    const Status rejected = rc == 0 ? api->set_real(c, VR_TAU, 1, &nan_value) : ERROR;
    if (rc == 0 && rejected == OK) {
        fprintf(stderr, "cycles: cycle %d: tau1 = NaN was not rejected\n", cycle);
        rc = -1;
    }
    if (rc == 0 && ((rejected < ERROR && api->terminate(c) != OK) || api->reset(c) != OK)) {
        fprintf(stderr, "cycles: cycle %d: fmi2Terminate or fmi2Reset failed\n", cycle);
        rc = -1;
    }
    api->free_instance(c);
    return rc;
}

int main(int argc, char **argv)
{
    Api api;
    if (argc != 5 || atoi(argv[4]) <= 0) {
        fprintf(stderr, "usage: %s SO RESOURCE_URI GUID N\n", argv[0]);
        return 2;
    }
    const int n = atoi(argv[4]);
    void *lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (lib == NULL) {
        fprintf(stderr, "cycles: dlopen failed: %s\n", dlerror());
        return 1;
    }
    int rc = load_api(lib, &api) ? 1 : 0;
    for (int cycle = 0; rc == 0 && cycle < n; cycle++) {
        if (one_cycle(&api, argv[2], argv[3], cycle)) rc = 1;
    }
    /* no dlclose: a leak report then still names the FMU's functions */
    (void)lib;
    if (rc == 0 && messages < n) {
        fprintf(stderr, "cycles: only %d log messages in %d cycles\n", messages, n);
        rc = 1;
    }
    if (rc == 0) printf("cycles %d ok\n", n);
    return rc;
}
