/* Prints leg3d_audit_dynamics_terms at the state given on the command line (NQ positions, then
 * NQ velocities), one output per line, %.17g, and calls it once more with every output NULL.
 * Compiled by tests/test_audit.py against the folder of tests/test_audit.py's 3D leg. */
#include "leg3d_audit.h"

#include <stdio.h>
#include <stdlib.h>

#define NQ LEG3D_AUDIT_NQ
#define NU LEG3D_AUDIT_NU
#define NC LEG3D_AUDIT_NC
#define NL LEG3D_AUDIT_NL

static void print_row(const char* name, const double* x, int n) {
    int i;
    printf("%s", name);
    for (i = 0; i < n; ++i) printf(" %.17g", x[i]);
    printf("\n");
}

int main(int argc, char** argv) {
    double q[NQ], v[NQ], M[NQ * NQ], h[NQ], B[NQ * NU], JL[NL * NQ], Jc[NC * NQ], Jcdv[NC], phi[NC], energy[2];
    leg3d_audit_solver* s;
    int i, rc;
    if (argc != 1 + 2 * NQ) {
        fprintf(stderr, "usage: %s q[%d] v[%d]\n", argv[0], NQ, NQ);
        return 2;
    }
    for (i = 0; i < NQ; ++i) {
        q[i] = atof(argv[1 + i]);
        v[i] = atof(argv[1 + NQ + i]);
    }
    s = leg3d_audit_create();
    if (!s) return 3;
    rc = leg3d_audit_dynamics_terms(s, q, v, M, h, B, JL, Jc, Jcdv, phi, energy);
    rc |= leg3d_audit_dynamics_terms(s, q, v, NULL, NULL, NULL, NULL, NULL, NULL, NULL, NULL);
    print_row("M", M, NQ * NQ);
    print_row("h", h, NQ);
    print_row("B", B, NQ * NU);
    print_row("JL", JL, NL * NQ);
    print_row("Jc", Jc, NC * NQ);
    print_row("Jc_dot_v", Jcdv, NC);
    print_row("phi", phi, NC);
    print_row("energy", energy, 2);
    leg3d_audit_free(s);
    return rc;
}
