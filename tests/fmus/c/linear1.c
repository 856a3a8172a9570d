/* linear1: y = k*u + b as an FMI 1.0 co-simulation FMU (maritime legacy FMUs still are). */
#include <stdlib.h>
#include <string.h>
/* FMI 1.0 types, declared here (FMI 1.0 prefixes every function with the model identifier) */
typedef void* fmiComponent;
typedef unsigned int fmiValueReference;
typedef double fmiReal;
typedef int fmiInteger;
typedef char fmiBoolean;
typedef const char* fmiString;
typedef enum { fmiOK, fmiWarning, fmiDiscard, fmiError, fmiFatal, fmiPending } fmiStatus;
typedef enum { fmiDoStepStatus, fmiPendingStatus, fmiLastSuccessfulTime } fmiStatusKind;
typedef struct { void* logger; void* allocateMemory; void* freeMemory; void* stepFinished; } fmiCallbackFunctions;
#define fmiTrue 1
#define fmiFalse 0
#define DllExport __attribute__((visibility("default")))
#define P(name) linear1_##name

typedef struct { double r[4]; } M;  /* u, y, k, b */

DllExport const char* P(fmiGetTypesPlatform)(void) { return "standard32"; }
DllExport const char* P(fmiGetVersion)(void) { return "1.0"; }
DllExport fmiComponent P(fmiInstantiateSlave)(fmiString n, fmiString g, fmiString loc, fmiString mime,
    fmiReal timeout, fmiBoolean vis, fmiBoolean inter, fmiCallbackFunctions f, fmiBoolean log) {
    (void)n; (void)g; (void)loc; (void)mime; (void)timeout; (void)vis; (void)inter; (void)f; (void)log;
    M* m = (M*)calloc(1, sizeof(M)); m->r[2] = 1.0; return m;
}
DllExport fmiStatus P(fmiInitializeSlave)(fmiComponent c, fmiReal t0, fmiBoolean sd, fmiReal t1) {
    M* m = (M*)c; (void)t0; (void)sd; (void)t1; m->r[1] = m->r[2] * m->r[0] + m->r[3]; return fmiOK;
}
DllExport fmiStatus P(fmiTerminateSlave)(fmiComponent c) { (void)c; return fmiOK; }
DllExport fmiStatus P(fmiResetSlave)(fmiComponent c) { (void)c; return fmiOK; }
DllExport void P(fmiFreeSlaveInstance)(fmiComponent c) { free(c); }
DllExport fmiStatus P(fmiSetDebugLogging)(fmiComponent c, fmiBoolean on) { (void)c; (void)on; return fmiOK; }
DllExport fmiStatus P(fmiSetRealInputDerivatives)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiInteger o[], const fmiReal v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmiError; }
DllExport fmiStatus P(fmiGetRealOutputDerivatives)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiInteger o[], fmiReal v[]) { (void)c; (void)vr; (void)n; (void)o; (void)v; return fmiError; }
DllExport fmiStatus P(fmiCancelStep)(fmiComponent c) { (void)c; return fmiError; }
DllExport fmiStatus P(fmiDoStep)(fmiComponent c, fmiReal t, fmiReal h, fmiBoolean ns) {
    M* m = (M*)c; (void)t; (void)h; (void)ns; m->r[1] = m->r[2] * m->r[0] + m->r[3]; return fmiOK;
}
DllExport fmiStatus P(fmiGetStatus)(fmiComponent c, const fmiStatusKind s, fmiStatus* v) { (void)c; (void)s; (void)v; return fmiDiscard; }
DllExport fmiStatus P(fmiGetRealStatus)(fmiComponent c, const fmiStatusKind s, fmiReal* v) { (void)c; (void)s; (void)v; return fmiDiscard; }
DllExport fmiStatus P(fmiGetIntegerStatus)(fmiComponent c, const fmiStatusKind s, fmiInteger* v) { (void)c; (void)s; (void)v; return fmiDiscard; }
DllExport fmiStatus P(fmiGetBooleanStatus)(fmiComponent c, const fmiStatusKind s, fmiBoolean* v) { (void)c; (void)s; *v = fmiFalse; return fmiOK; }
DllExport fmiStatus P(fmiGetStringStatus)(fmiComponent c, const fmiStatusKind s, fmiString* v) { (void)c; (void)s; (void)v; return fmiDiscard; }
DllExport fmiStatus P(fmiGetReal)(fmiComponent c, const fmiValueReference vr[], size_t n, fmiReal v[]) {
    M* m = (M*)c; for (size_t i = 0; i < n; i++) { if (vr[i] > 3) return fmiError; v[i] = m->r[vr[i]]; } return fmiOK;
}
DllExport fmiStatus P(fmiSetReal)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiReal v[]) {
    M* m = (M*)c; for (size_t i = 0; i < n; i++) { if (vr[i] > 3 || vr[i] == 1) return fmiError; m->r[vr[i]] = v[i]; } return fmiOK;
}
DllExport fmiStatus P(fmiGetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n, fmiInteger v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
DllExport fmiStatus P(fmiSetInteger)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiInteger v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
DllExport fmiStatus P(fmiGetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n, fmiBoolean v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
DllExport fmiStatus P(fmiSetBoolean)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiBoolean v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
DllExport fmiStatus P(fmiGetString)(fmiComponent c, const fmiValueReference vr[], size_t n, fmiString v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
DllExport fmiStatus P(fmiSetString)(fmiComponent c, const fmiValueReference vr[], size_t n, const fmiString v[]) { (void)c; (void)vr; (void)v; return n ? fmiError : fmiOK; }
