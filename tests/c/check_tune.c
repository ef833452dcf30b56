/* Prints the OpenBLAS thread count of this process, then (with the argument "tune") what
 * pendulum2_absolute_tune_process set and the thread count after it, and solves once.
 * Compiled by tests/test_tuning.py against the tests' 2-link pendulum (absolute). */
#define _GNU_SOURCE
#include "pendulum2_absolute.h"

#include <dlfcn.h>
#include <stdio.h>
#include <string.h>

typedef int (*get_threads_fn)(void);

/* OpenBLAS's own thread count (this program links Ipopt, so its OpenBLAS is in the global
 * scope); -1 without an OpenBLAS. */
static int blas_threads(void) {
    void* symbol = dlsym(RTLD_DEFAULT, "openblas_get_num_threads");
    get_threads_fn get;
    if (symbol == NULL) return -1;
    memcpy(&get, &symbol, sizeof get);
    return get();
}

int main(int argc, char** argv) {
    pendulum2_absolute_solver* s;
    int status;
    printf("threads %d\n", blas_threads());
    if (argc > 1 && strcmp(argv[1], "tune") == 0) {
        printf("tuned %d\n", pendulum2_absolute_tune_process());
        printf("threads %d\n", blas_threads());
    }
    s = pendulum2_absolute_create();
    if (s == NULL) return 3;
    pendulum2_absolute_set_option_int(s, "print_level", 0);
    pendulum2_absolute_set_option_str(s, "sb", "yes");
    status = pendulum2_absolute_solve(s, NULL, NULL, NULL);
    printf("status %d\n", status);
    pendulum2_absolute_free(s);
    return 0;
}
