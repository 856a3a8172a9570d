/* Reads the first character of resources/y.txt: the Integer output y is its code. */
#include <stdio.h>
#include <string.h>
#include "model.h"

static void model_start(Model *m) { m->i[S_Y] = 0; }
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    char path[4200];
    snprintf(path, sizeof path, "%sy.txt", m->resources ? m->resources : "");
    FILE *f = fopen(path, "r");
    if (!f) {
        char msg[4300];
        snprintf(msg, sizeof msg, "cannot open %s", path);
        model_log(m, msg);
        return 1;
    }
    int c = fgetc(f);
    fclose(f);
    m->i[S_Y] = c;
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
