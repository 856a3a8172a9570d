/* Load an FMI 2.0 CS FMU's shared library with dlopen, with no Python anywhere, set the
 * six wrench inputs, step once, print the eight thrust setpoints. Used by the tests to
 * show that the allocation FMU runs without Python. */
#include <dlfcn.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)s; (void)c; fprintf(stderr, "%s\n", m);
}

int main(int argc, char** argv) {
    if (argc != 8) { fprintf(stderr, "usage: harness LIB X Y Z K M N\n"); return 2; }
    void* h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 3; }
    fmi2InstantiateTYPE* inst = (fmi2InstantiateTYPE*)dlsym(h, "fmi2Instantiate");
    fmi2SetRealTYPE* set = (fmi2SetRealTYPE*)dlsym(h, "fmi2SetReal");
    fmi2GetRealTYPE* get = (fmi2GetRealTYPE*)dlsym(h, "fmi2GetReal");
    fmi2DoStepTYPE* step = (fmi2DoStepTYPE*)dlsym(h, "fmi2DoStep");
    fmi2EnterInitializationModeTYPE* enter = (fmi2EnterInitializationModeTYPE*)dlsym(h, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE* exit_ = (fmi2ExitInitializationModeTYPE*)dlsym(h, "fmi2ExitInitializationMode");
    fmi2FreeInstanceTYPE* freei = (fmi2FreeInstanceTYPE*)dlsym(h, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("harness", fmi2CoSimulation, "", "", &cb, fmi2False, fmi2False);
    if (!c) return 4;
    fmi2ValueReference in[6] = {0, 1, 2, 3, 4, 5};
    fmi2Real tau[6];
    for (int i = 0; i < 6; i++) tau[i] = atof(argv[2 + i]);
    enter(c);
    set(c, in, 6, tau);
    exit_(c);
    step(c, 0.0, 0.1, fmi2True);
    fmi2ValueReference out[8] = {6, 7, 8, 9, 10, 11, 12, 13};
    fmi2Real f[8];
    if (get(c, out, 8, f) != fmi2OK) return 5;
    for (int i = 0; i < 8; i++) printf("%.17g\n", f[i]);
    freei(c);
    return 0;
}
