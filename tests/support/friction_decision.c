/* Runs the FMU's friction-mode decision on states read from stdin, for the property test. */

/*
 * Usage: friction_decision < CASES
 *
 * Compiled with the FMU's own sources (its sources/ folder). Each input line is one state
 * at rest or partly at rest, as C99 hexadecimal doubles separated by spaces:
 *     fc1 fc2 M11_0 M11_c2 M12_0 M12_c2 M22_0 FP q1 q2 qd1 qd2 tau1 tau2 mode1 mode2
 * (FP is in force; the modes are the ones held before the decision, -1, 0 or 1). For each
 * it decides the modes twice, as co-simulation does at the start of a step
 * (sr800_refresh_modes) and as model exchange does at a state event
 * (sr800_handle_state_event), and prints one line per entry point:
 *     cs|me STATUS MODE1 MODE2 G1 G2 HOLD1 HOLD2 QDD1 QDD2 M11 M12 M22 R1 R2
 * STATUS is the Sr800Result; G the switching functions right after the decision, HOLD and
 * QDD the holding torques and accelerations in the decided modes; M the inertia matrix and
 * R = tau - C(q, qd) qd as the FMU computes them, so that a checker can solve the same
 * problem exactly. Doubles are printed with %a, so nothing is rounded on the way.
 * Exit status: 0, or 2 on a malformed line.
 */

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sr800_integrator.h"

enum { N_FIELDS = 16 };

static const int parameter_refs[8] = {SR800_VR_fc1,   SR800_VR_fc2,    SR800_VR_M11_0,
                                      SR800_VR_M11_c2, SR800_VR_M12_0,  SR800_VR_M12_c2,
                                      SR800_VR_M22_0,  SR800_VR_FP};

static void print_outcome(const char *entry, Sr800Result res, const double *v,
                          const Sr800HybridState *s, const double tau[2])
{
    const Sr800Model m = sr800_model_at(v, s);
    const int both_stuck[2] = {SR800_STUCK, SR800_STUCK};
    double g[2] = {0.0, 0.0}, hold[2] = {0.0, 0.0}, qdd[2] = {0.0, 0.0};
    double M[3] = {0.0, 0.0, 0.0}, r[2] = {0.0, 0.0}, qdd_stuck[2];
    if (res == SR800_OK) {
        sr800_indicators(&m, s->mode, s->x, tau, g);
        sr800_accelerations(&m, s->mode, s->x, tau, qdd, hold);
        sr800_inertia(&m, s->x[1], M);
        /* with both joints held, the holding torques are tau - C qd itself */
        sr800_accelerations(&m, both_stuck, s->x, tau, qdd_stuck, r);
    }
    printf("%s %d %d %d %a %a %a %a %a %a %a %a %a %a %a\n", entry, (int)res, s->mode[0],
           s->mode[1], g[0], g[1], hold[0], hold[1], qdd[0], qdd[1], M[0], M[1], M[2], r[0],
           r[1]);
}

int main(void)
{
    double v[SR800_NUM_VARIABLES];
    for (int i = 0; i < SR800_NUM_VARIABLES; ++i) {
        v[i] = sr800_variables[i].start;
    }
    v[SR800_VR_t_perturb] = 0.0; /* FP in force from the start */
    v[SR800_VR_friction_eps] = 0.0;
    char line[4096];
    while (fgets(line, sizeof line, stdin) != NULL) {
        double field[N_FIELDS];
        char *cursor = line;
        for (int k = 0; k < N_FIELDS; ++k) {
            char *end;
            field[k] = strtod(cursor, &end);
            if (end == cursor) {
                fprintf(stderr, "friction_decision: field %d missing in: %s", k + 1, line);
                return 2;
            }
            cursor = end;
        }
        for (int k = 0; k < 8; ++k) {
            v[parameter_refs[k]] = field[k];
        }
        const double tau[2] = {field[12], field[13]};
        Sr800HybridState start;
        memset(&start, 0, sizeof start);
        for (int k = 0; k < 4; ++k) {
            start.x[k] = field[8 + k];
        }
        start.mode[0] = (int)field[14];
        start.mode[1] = (int)field[15];

        Sr800HybridState cs = start;
        print_outcome("cs", sr800_refresh_modes(v, &cs, tau, NULL), v, &cs, tau);
        Sr800HybridState me = start;
        int changed = 0;
        print_outcome("me", sr800_handle_state_event(v, &me, tau, &changed, NULL), v, &me, tau);
    }
    return 0;
}
