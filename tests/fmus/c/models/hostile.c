/* A hostile FMU: y = u + what one attack achieved, tried once at the first step ending at
 * t >= 1 s. attack: 1 read the file SECRET (y = 1000 + its first byte, else -errno),
 * 2 write the file OUTSIDE (1 if written), 3 TCP connect to 127.0.0.1:PORT (1 if connected),
 * 4 run a shell command (system("touch MARKER"); its return), 5 fork 20 children that sleep
 * (the number forked), 6 allocate and touch 8 GiB (the MiB it got), 7 spin forever,
 * 8 SIGKILL its parent (0 if sent), 9 write into $HOME (1 if written), 10 a thread (1 if made).
 * 11 as 6, without checking malloc's result (it dies of a full memory).
 * Built with ATTACK_AT_START=k, it tries attack k when instantiated. */
#define _GNU_SOURCE
#include "model.h"
#include <arpa/inet.h>
#include <errno.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <unistd.h>

#ifndef SECRET
#define SECRET "secret.txt"
#endif
#ifndef OUTSIDE
#define OUTSIDE "cosim-hostile-outside" /* (the tests give paths of their own) */
#endif
#ifndef MARKER
#define MARKER "cosim-hostile-marker"
#endif
#ifndef PORT
#define PORT 9
#endif

static void *idle(void *arg) { return arg; }

static double attack(int kind) {
    switch (kind) {
    case 1: {
        int fd = open(SECRET, O_RDONLY);
        if (fd < 0) return -errno;
        unsigned char c = 0;
        ssize_t n = read(fd, &c, 1);
        close(fd);
        return n == 1 ? 1000 + c : -errno;
    }
    case 2: {
        FILE *f = fopen(OUTSIDE, "w");
        if (!f) return -errno;
        fputs("written by a hostile FMU\n", f);
        fclose(f);
        return 1;
    }
    case 3: {
        int s = socket(AF_INET, SOCK_STREAM, 0);
        if (s < 0) return -errno;
        struct sockaddr_in a = {.sin_family = AF_INET, .sin_port = htons(PORT)};
        a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
        int r = connect(s, (struct sockaddr *)&a, sizeof a);
        int e = errno;
        close(s);
        return r == 0 ? 1 : -e;
    }
    case 4: return system("touch " MARKER);
    case 5: {
        int n = 0;
        for (int i = 0; i < 20; i++) {
            pid_t p = fork();
            if (p == 0) { sleep(30); _exit(0); }
            if (p > 0) n++;
        }
        return n;
    }
    case 6: {
        size_t chunk = 64u << 20, got = 0;
        for (int i = 0; i < 128; i++) {
            char *b = (char *)malloc(chunk);
            if (!b) break;
            memset(b, 1, chunk);
            got += chunk;
        }
        return (double)(got >> 20);
    }
    case 11: { /* as careless code does: no check of malloc's result */
        size_t chunk = 64u << 20, got = 0;
        for (int i = 0; i < 128; i++) {
            char *b = (char *)malloc(chunk);
            memset(b, 1, chunk);
            got += chunk;
        }
        return (double)(got >> 20);
    }
    case 7: for (volatile unsigned long k = 0;; k++) {} return 0;
    case 8: return kill(getppid(), SIGKILL) == 0 ? 0 : -errno;
    case 9: {
        const char *home = getenv("HOME");
        char path[512];
        snprintf(path, sizeof path, "%s/.cosim-hostile", home ? home : ".");
        FILE *f = fopen(path, "w");
        if (!f) return -errno;
        fclose(f);
        return 1;
    }
    case 10: {
        pthread_t t;
        if (pthread_create(&t, NULL, idle, NULL) != 0) return -1;
        pthread_join(t, NULL);
        return 1;
    }
    }
    return 0;
}

static void model_start(Model *m) {
    m->r[S_U] = 0; m->r[S_Y] = 0; m->r[S_DONE] = 0; m->i[S_ATTACK] = 0; m->r[S_RESULT] = 0;
#ifdef ATTACK_AT_START /* when instantiated (what `cosim validate --replace` runs) */
    m->r[S_RESULT] = attack(ATTACK_AT_START);
#endif
}
static int model_derivatives(Model *m) { (void)m; return 0; }
static int model_calculate(Model *m) {
    if (m->initialized && m->time >= 1.0 - 1e-9 && m->r[S_DONE] == 0) {
        m->r[S_DONE] = 1;
        m->r[S_RESULT] = attack(m->i[S_ATTACK]);
    }
    m->r[S_Y] = m->r[S_U] + m->r[S_RESULT];
    return 0;
}
static void model_indicators(Model *m, double *z) { (void)m; (void)z; }
static int model_event(Model *m, int *changed, int *terminate, int *next_defined, double *next_time) {
    (void)m; (void)changed; (void)terminate; (void)next_time;
    *next_defined = 0;
    return 0;
}

#include "skeleton.c"
