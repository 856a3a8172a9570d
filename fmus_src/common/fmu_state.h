/* The FMU state functions of a hand-written C FMU whose state is one struct of plain values.
 *
 * The FMU defines the struct of what its state is (no pointers: the values it computes with)
 * and two functions copying it out of and into its instance, then expands one macro:
 *
 *     typedef struct { double r[NR]; double time; } Saved;
 *     static void save(const Model *m, Saved *s);
 *     static void load(Model *m, const Saved *s);
 *     FMI2_STATE_FUNCTIONS(Model, Saved, save, load, "allocation-1")
 *
 * (FMI3_STATE_FUNCTIONS for an FMI 3.0 FMU). A state copy is the struct after a header that
 * names the FMU and the layout (the tag string's hash, the struct's size); the serialized
 * form is those bytes, so a state is only restored into the FMU that made it, and a wrong
 * one is an error status, never a crash.
 */
#ifndef COSIM_FMU_STATE_H
#define COSIM_FMU_STATE_H

#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define FMU_STATE_MAGIC 0x54534d43u /* "CMST" */

static uint32_t fmu_state_tag(const char *tag) { /* FNV-1a */
    uint32_t h = 2166136261u;
    for (const char *p = tag; *p; p++) h = (h ^ (uint8_t)*p) * 16777619u;
    return h;
}

#define FMU_STATE_HEADER \
    uint32_t magic;      \
    uint32_t tag;        \
    uint64_t size

#define FMU_STATE_COMMON(M, S, SAVE, LOAD, TAG)                                                       \
    typedef struct { FMU_STATE_HEADER; S body; } FmuStateBlob;                                        \
    static int fmu_state_get(const M *m, void **state) {                                              \
        FmuStateBlob *b = (FmuStateBlob *)(*state ? *state : malloc(sizeof(FmuStateBlob)));          \
        if (!b) return 3;                                                                             \
        memset(b, 0, sizeof *b);                                                                      \
        b->magic = FMU_STATE_MAGIC;                                                                   \
        b->tag = fmu_state_tag(TAG);                                                                  \
        b->size = sizeof(FmuStateBlob);                                                               \
        SAVE(m, &b->body);                                                                            \
        *state = b;                                                                                   \
        return 0;                                                                                     \
    }                                                                                                 \
    static int fmu_state_valid(const FmuStateBlob *b, size_t n) {                                     \
        return b && n == sizeof(FmuStateBlob) && b->magic == FMU_STATE_MAGIC &&                       \
               b->tag == fmu_state_tag(TAG) && b->size == sizeof(FmuStateBlob);                       \
    }                                                                                                 \
    static int fmu_state_set(M *m, const void *state) {                                               \
        const FmuStateBlob *b = (const FmuStateBlob *)state;                                          \
        if (!fmu_state_valid(b, sizeof(FmuStateBlob))) return 3;                                      \
        LOAD(m, &b->body);                                                                            \
        return 0;                                                                                     \
    }                                                                                                 \
    static int fmu_state_free(void **state) {                                                         \
        if (state && *state) {                                                                        \
            free(*state);                                                                             \
            *state = NULL;                                                                            \
        }                                                                                             \
        return 0;                                                                                     \
    }                                                                                                 \
    static int fmu_state_serialize(const void *state, unsigned char *bytes, size_t n) {               \
        if (!state || n < sizeof(FmuStateBlob)) return 3;                                             \
        memcpy(bytes, state, sizeof(FmuStateBlob));                                                   \
        return 0;                                                                                     \
    }                                                                                                 \
    static int fmu_state_deserialize(const unsigned char *bytes, size_t n, void **state) {            \
        FmuStateBlob tmp;                                                                             \
        if (n != sizeof(FmuStateBlob)) return 3;                                                      \
        memcpy(&tmp, bytes, n);                                                                       \
        if (!fmu_state_valid(&tmp, n)) return 3;                                                      \
        FmuStateBlob *b = (FmuStateBlob *)(*state ? *state : malloc(sizeof(FmuStateBlob)));          \
        if (!b) return 3;                                                                             \
        *b = tmp;                                                                                     \
        *state = b;                                                                                   \
        return 0;                                                                                     \
    }

#define FMI2_STATE_FUNCTIONS(M, S, SAVE, LOAD, TAG)                                                   \
    FMU_STATE_COMMON(M, S, SAVE, LOAD, TAG)                                                           \
    fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) {                                    \
        return (fmi2Status)fmu_state_get((const M *)c, s);                                            \
    }                                                                                                 \
    fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) {                                     \
        return (fmi2Status)fmu_state_set((M *)c, s);                                                  \
    }                                                                                                 \
    fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) {                                   \
        (void)c;                                                                                      \
        return (fmi2Status)fmu_state_free(s);                                                         \
    }                                                                                                 \
    fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *n) {               \
        (void)c; (void)s;                                                                             \
        *n = sizeof(FmuStateBlob);                                                                    \
        return fmi2OK;                                                                                \
    }                                                                                                 \
    fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t n) {       \
        (void)c;                                                                                      \
        return (fmi2Status)fmu_state_serialize(s, (unsigned char *)b, n);                             \
    }                                                                                                 \
    fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t n, fmi2FMUstate *s) { \
        (void)c;                                                                                      \
        return (fmi2Status)fmu_state_deserialize((const unsigned char *)b, n, s);                     \
    }

#define FMI3_STATE_FUNCTIONS(M, S, SAVE, LOAD, TAG)                                                   \
    FMU_STATE_COMMON(M, S, SAVE, LOAD, TAG)                                                           \
    fmi3Status fmi3GetFMUState(fmi3Instance c, fmi3FMUState *s) {                                     \
        return (fmi3Status)fmu_state_get((const M *)c, s);                                            \
    }                                                                                                 \
    fmi3Status fmi3SetFMUState(fmi3Instance c, fmi3FMUState s) {                                      \
        return (fmi3Status)fmu_state_set((M *)c, s);                                                  \
    }                                                                                                 \
    fmi3Status fmi3FreeFMUState(fmi3Instance c, fmi3FMUState *s) {                                    \
        (void)c;                                                                                      \
        return (fmi3Status)fmu_state_free(s);                                                         \
    }                                                                                                 \
    fmi3Status fmi3SerializedFMUStateSize(fmi3Instance c, fmi3FMUState s, size_t *n) {                \
        (void)c; (void)s;                                                                             \
        *n = sizeof(FmuStateBlob);                                                                    \
        return fmi3OK;                                                                                \
    }                                                                                                 \
    fmi3Status fmi3SerializeFMUState(fmi3Instance c, fmi3FMUState s, fmi3Byte b[], size_t n) {        \
        (void)c;                                                                                      \
        return (fmi3Status)fmu_state_serialize(s, (unsigned char *)b, n);                             \
    }                                                                                                 \
    fmi3Status fmi3DeserializeFMUState(fmi3Instance c, const fmi3Byte b[], size_t n, fmi3FMUState *s) { \
        (void)c;                                                                                      \
        return (fmi3Status)fmu_state_deserialize((const unsigned char *)b, n, s);                     \
    }

#endif
