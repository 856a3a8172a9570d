/* cosim's noise generator, the C half: the same numbers as components/noise.py (which
 * says how they are made: PCG64 XSL-RR 128/64 seeded by SplitMix64, uniform from the top 53
 * bits, normal by Marsaglia's polar method). A model keeps a CosimNoise in its memory, so it
 * is part of the FMU state. */
#ifndef COSIM_CFMU_NOISE_H
#define COSIM_CFMU_NOISE_H

#include <math.h>
#include <stdint.h>

typedef unsigned __int128 cosim_u128;

typedef struct {
    cosim_u128 state, inc;
    double spare;
    int has_spare;
} CosimNoise;

#define COSIM_NOISE_MULT (((cosim_u128)0x2360ED051FC65DA4ULL << 64) | 0x4385DF649FCCF645ULL)
#define COSIM_NOISE_GOLDEN 0x9E3779B97F4A7C15ULL

static uint64_t cosim_splitmix64(uint64_t *z) {
    uint64_t x = (*z += COSIM_NOISE_GOLDEN);
    x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
    x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
    return x ^ (x >> 31);
}

static uint64_t cosim_noise_next64(CosimNoise *g) {
    g->state = g->state * COSIM_NOISE_MULT + g->inc;
    uint64_t x = (uint64_t)(g->state >> 64) ^ (uint64_t)g->state;
    unsigned rot = (unsigned)(g->state >> 122);
    return (x >> rot) | (x << ((-rot) & 63));
}

static void cosim_noise_seed(CosimNoise *g, int64_t seed, uint64_t stream) {
    uint64_t z = (uint64_t)seed ^ (stream * COSIM_NOISE_GOLDEN), w[4];
    for (int k = 0; k < 4; k++) w[k] = cosim_splitmix64(&z);
    g->state = ((cosim_u128)w[0] << 64) | w[1];
    g->inc = ((((cosim_u128)w[2] << 64) | w[3]) << 1) | 1;
    g->spare = 0.0;
    g->has_spare = 0;
    cosim_noise_next64(g);
}

static double cosim_noise_uniform(CosimNoise *g) {
    return (double)(cosim_noise_next64(g) >> 11) * (1.0 / 9007199254740992.0);
}

static double cosim_noise_normal(CosimNoise *g) {
    if (g->has_spare) {
        g->has_spare = 0;
        return g->spare;
    }
    for (;;) {
        double u = 2.0 * cosim_noise_uniform(g) - 1.0;
        double v = 2.0 * cosim_noise_uniform(g) - 1.0;
        double s = u * u + v * v;
        if (0.0 < s && s < 1.0) {
            double f = sqrt(-2.0 * log(s) / s);
            g->spare = v * f;
            g->has_spare = 1;
            return u * f;
        }
    }
}

#endif
