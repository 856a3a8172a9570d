/* Instantiate an FMI 2.0 co-simulation FMU from a C program (no Python of ours anywhere):
 * fmu_instantiate LIB GUID RESOURCE_URI. Prints every log message as "status: message",
 * initializes and steps once; exits 0 when all of that succeeded. */
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"

static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    va_list ap;
    (void)e; (void)n; (void)c;
    printf("%d: ", (int)s);
    va_start(ap, m);
    vprintf(m, ap);
    va_end(ap);
    printf("\n");
    fflush(stdout);
}

int main(int argc, char **argv) {
    if (argc != 4) { fprintf(stderr, "usage: fmu_instantiate LIB GUID RESOURCE_URI\n"); return 2; }
    void *h = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!h) { fprintf(stderr, "%s\n", dlerror()); return 3; }
    fmi2InstantiateTYPE *inst = (fmi2InstantiateTYPE *)dlsym(h, "fmi2Instantiate");
    fmi2SetupExperimentTYPE *setup = (fmi2SetupExperimentTYPE *)dlsym(h, "fmi2SetupExperiment");
    fmi2EnterInitializationModeTYPE *enter = (fmi2EnterInitializationModeTYPE *)dlsym(h, "fmi2EnterInitializationMode");
    fmi2ExitInitializationModeTYPE *exit_ = (fmi2ExitInitializationModeTYPE *)dlsym(h, "fmi2ExitInitializationMode");
    fmi2DoStepTYPE *step = (fmi2DoStepTYPE *)dlsym(h, "fmi2DoStep");
    fmi2FreeInstanceTYPE *freei = (fmi2FreeInstanceTYPE *)dlsym(h, "fmi2FreeInstance");
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    fmi2Component c = inst("probe", fmi2CoSimulation, argv[2], argv[3], &cb, fmi2False, fmi2True);
    if (!c) return 4;
    if (setup(c, fmi2False, 0.0, 0.0, fmi2False, 0.0) > fmi2Warning) return 5;
    if (enter(c) > fmi2Warning || exit_(c) > fmi2Warning) return 6;
    if (step(c, 0.0, 0.1, fmi2True) > fmi2Warning) return 7;
    freei(c);
    return 0;
}
