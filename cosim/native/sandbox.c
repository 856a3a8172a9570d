/* The sandbox of an isolated FMU's worker (``--sandbox``): applied in the worker, while it is
 * single-threaded, before the FMU's library is loaded. Layers, all unprivileged:
 *
 * - resource limits (address space for data, open files, core dumps, file size);
 * - no_new_privs;
 * - Landlock: the file system reads only what the policy lists (the FMU, the system's
 *   libraries, the interpreter) and writes only the scratch folder; TCP only to the allowed
 *   ports (ABI >= 4); no abstract UNIX sockets or signals outside the domain (ABI >= 6);
 * - seccomp-bpf: no exec, no fork (threads only), no new namespaces or mounts, no ptrace or
 *   access to other processes' memory, signals only to itself, no sockets (but those the
 *   policy allows), no io_uring, bpf, perf, keyrings, SysV IPC or TIOCSTI.
 *
 * What the FMU tried and was denied is reported on a pipe to the master: a seccomp denial
 * (SIGSYS, trapped: the call returns EPERM) by the handler here, a file or connection the
 * kernel refused (EACCES/EPERM from Landlock) by the libc functions this library interposes
 * (the worker is started with it in LD_PRELOAD; outside an active sandbox they only pass on).
 * Records are fixed-size and written with one write(2), so they never interleave.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <errno.h>
#include <fcntl.h>
#include <linux/audit.h>
#include <linux/filter.h>
#include <linux/seccomp.h>
#include <signal.h>
#include <stdarg.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/prctl.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <ucontext.h>
#include <unistd.h>

/* Landlock (linux/landlock.h of a newer kernel than the build host may have) */
#define LL_CREATE 444
#define LL_ADD 445
#define LL_RESTRICT 446
#define LL_VERSION (1u << 0)
#define LL_RULE_PATH 1
#define LL_RULE_PORT 2
#define FS_EXECUTE (1ull << 0)
#define FS_WRITE_FILE (1ull << 1)
#define FS_READ_FILE (1ull << 2)
#define FS_READ_DIR (1ull << 3)
#define FS_REFER (1ull << 13)
#define FS_TRUNCATE (1ull << 14)
#define FS_IOCTL_DEV (1ull << 15)
#define NET_BIND_TCP (1ull << 0)
#define NET_CONNECT_TCP (1ull << 1)
#define SCOPE_ABSTRACT (1ull << 0)
#define SCOPE_SIGNAL (1ull << 1)

struct ll_ruleset { uint64_t fs, net, scoped; };
struct ll_path { uint64_t allowed; int32_t parent_fd; } __attribute__((packed));
struct ll_port { uint64_t allowed, port; };

enum { DENY_SYSCALL = 1, DENY_FILE = 2, DENY_CONNECT = 3, MEMORY = 4 };

typedef struct {
    int32_t kind;  /* DENY_* or MEMORY */
    int32_t nr;    /* the system call (DENY_SYSCALL), else 0 */
    double time;   /* the FMU's time (the step it was in), NaN before the first */
    int64_t value; /* MEMORY: peak resident kB */
    char detail[232];
} record_t;

static int report_fd = -1;
static volatile int active;
static const volatile double *time_ptr;

static void report(int kind, int nr, const char *detail) {
    if (report_fd < 0) return;
    record_t r;
    memset(&r, 0, sizeof r);
    r.kind = kind;
    r.nr = nr;
    r.time = time_ptr ? *time_ptr : __builtin_nan("");
    if (detail) {
        size_t n = strlen(detail);
        if (n >= sizeof r.detail) n = sizeof r.detail - 1;
        memcpy(r.detail, detail, n);
    }
    ssize_t w = write(report_fd, &r, sizeof r); /* one write: atomic below PIPE_BUF */
    (void)w;
}

int cosim_sandbox_record_size(void) { return (int)sizeof(record_t); }

/* the serve loop's memory watch: a record whenever the peak passes another tenth of the limit */
static long mem_limit_kb, mem_next_kb;
void cosim_sandbox_memory_check(void) {
    if (!active || mem_limit_kb <= 0) return;
    struct rusage ru;
    if (getrusage(RUSAGE_SELF, &ru) == 0 && ru.ru_maxrss >= mem_next_kb) {
        record_t r;
        memset(&r, 0, sizeof r);
        r.kind = MEMORY;
        r.time = time_ptr ? *time_ptr : __builtin_nan("");
        r.value = ru.ru_maxrss;
        ssize_t w = write(report_fd, &r, sizeof r);
        (void)w;
        while (mem_next_kb <= ru.ru_maxrss) mem_next_kb += mem_limit_kb / 10;
    }
}

/* the worker's last word: its peak memory, whatever it was */
void cosim_sandbox_memory_final(void) {
    mem_next_kb = 0;
    cosim_sandbox_memory_check();
}

/* -- seccomp ------------------------------------------------------------------------- */

static void on_sigsys(int sig, siginfo_t *info, void *ctx) {
    (void)sig;
    int saved = errno;
    char buf[64];
    ucontext_t *uc = (ucontext_t *)ctx;
#if defined(__x86_64__)
    long a0 = uc->uc_mcontext.gregs[REG_RDI], a1 = uc->uc_mcontext.gregs[REG_RSI];
#else
    long a0 = 0, a1 = 0;
#endif
    if (info->si_syscall == SYS_socket)
        snprintf(buf, sizeof buf, "socket(domain %ld, type %ld)", a0, a1 & 0xff);
    else if (info->si_syscall == SYS_kill || info->si_syscall == SYS_tgkill)
        snprintf(buf, sizeof buf, "signal %ld to process %ld", info->si_syscall == SYS_kill ? a1 : 0L, a0);
    else
        snprintf(buf, sizeof buf, "system call %d", info->si_syscall);
    report(DENY_SYSCALL, info->si_syscall, buf);
#if defined(__x86_64__)
    uc->uc_mcontext.gregs[REG_RAX] = -EPERM;
#elif defined(__aarch64__)
    uc->uc_mcontext.regs[0] = (unsigned long long)-EPERM;
#endif
    errno = saved;
}

#define ARCH_NR AUDIT_ARCH_X86_64
#define OFF_NR offsetof(struct seccomp_data, nr)
#define OFF_ARCH offsetof(struct seccomp_data, arch)
#define OFF_ARG(i) (offsetof(struct seccomp_data, args) + 8 * (i))
#define STMT(c, k) ((struct sock_filter)BPF_STMT(c, k))
#define JUMP(c, k, t, f) ((struct sock_filter)BPF_JUMP(c, k, t, f))

typedef struct { struct sock_filter f[512]; int n; } prog_t;
static void add(prog_t *p, struct sock_filter x) { if (p->n < 512) p->f[p->n++] = x; }

/* deny `nr` outright (trapped: reported, EPERM) */
static void deny(prog_t *p, int nr) {
    add(p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, (uint32_t)nr, 0, 1));
    add(p, STMT(BPF_RET | BPF_K, SECCOMP_RET_TRAP));
}

/* allow `nr` only when its argument `arg` (low 32 bits) equals one of `ok` */
static void only_when(prog_t *p, int nr, int arg, const uint32_t *ok, int n_ok) {
    add(p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, (uint32_t)nr, 0, (uint8_t)(n_ok + 3)));
    add(p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_ARG(arg)));
    for (int i = 0; i < n_ok; i++) add(p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, ok[i], (uint8_t)(n_ok - i), 0));
    add(p, STMT(BPF_RET | BPF_K, SECCOMP_RET_TRAP));
    add(p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW));
    /* (the next check reloads nr) */
    add(p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_NR));
}

static int install_seccomp(int allow_inet, char *err, int errlen) {
    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_sigaction = on_sigsys;
    sa.sa_flags = SA_SIGINFO;
    if (sigaction(SIGSYS, &sa, NULL) != 0) {
        snprintf(err, errlen, "sigaction(SIGSYS): %s", strerror(errno));
        return -1;
    }
    prog_t p = {.n = 0};
    uint32_t me = (uint32_t)getpid();
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_ARCH));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, ARCH_NR, 1, 0));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_NR));
    add(&p, JUMP(BPF_JMP | BPF_JGE | BPF_K, 0x40000000u, 0, 1)); /* x32 */
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_KILL_PROCESS));
    /* clone3: ENOSYS, so that glibc's pthread_create falls back to clone (checked below) */
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_clone3, 0, 1));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | ENOSYS));
    /* clone: threads only (CLONE_THREAD set, no CLONE_NEW* namespace flag). A process is
     * refused with EPERM, not trapped: glibc's posix_spawn blocks every signal before it
     * clones, and a blocked SIGSYS kills; the interposed fork/spawn/exec functions report it */
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_clone, 0, 5));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_ARG(0)));
    add(&p, JUMP(BPF_JMP | BPF_JSET | BPF_K, 0x7E020000u /* CLONE_NEW* */, 1, 0));
    add(&p, JUMP(BPF_JMP | BPF_JSET | BPF_K, 0x00010000u /* CLONE_THREAD */, 2, 1));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_NR));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_fork, 1, 0));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_vfork, 0, 1));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EPERM));
    const int denied[] = {
        SYS_execve, SYS_execveat, SYS_ptrace, SYS_process_vm_readv, SYS_process_vm_writev,
        SYS_pidfd_open, SYS_pidfd_getfd, SYS_pidfd_send_signal, SYS_kcmp, SYS_unshare, SYS_setns, SYS_mount,
        SYS_umount2, SYS_pivot_root, SYS_chroot, SYS_open_tree, SYS_move_mount, SYS_fsopen, SYS_fsconfig,
        SYS_fsmount, SYS_fspick, SYS_mount_setattr, SYS_io_uring_setup, SYS_io_uring_enter,
        SYS_io_uring_register, SYS_bpf, SYS_perf_event_open, SYS_userfaultfd, SYS_keyctl, SYS_add_key,
        SYS_request_key, SYS_shmget, SYS_semget, SYS_msgget, SYS_mq_open, SYS_tkill, SYS_rt_sigqueueinfo,
        SYS_acct, SYS_reboot, SYS_kexec_load, SYS_init_module, SYS_finit_module, SYS_delete_module,
        SYS_swapon, SYS_swapoff, SYS_syslog, SYS_setpriority, SYS_sched_setscheduler, SYS_migrate_pages,
        SYS_move_pages,
    };
    for (size_t i = 0; i < sizeof denied / sizeof denied[0]; i++) deny(&p, denied[i]);
    uint32_t self_or_zero[] = {me, 0};
    only_when(&p, SYS_kill, 0, self_or_zero, 1);           /* kill(pid): itself only (not 0, not -1) */
    only_when(&p, SYS_tgkill, 0, self_or_zero, 1);         /* its own threads */
    only_when(&p, SYS_rt_tgsigqueueinfo, 0, self_or_zero, 1);
    only_when(&p, SYS_prlimit64, 0, self_or_zero, 2);      /* its own limits (0 = itself) */
    /* ioctl(TIOCSTI / TIOCLINUX): no input injected into a terminal */
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_ioctl, 0, 4));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_ARG(1)));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, 0x5412u, 1, 0));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, 0x541Cu, 0, 1));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_TRAP));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_NR));
    /* sockets: none (socketpair stays), or IPv4/IPv6 where the policy allows the network. A
     * UNIX socket is refused without a report: the C library tries nscd's on every user lookup */
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, SYS_socket, 0, 3));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_ARG(0)));
    add(&p, JUMP(BPF_JMP | BPF_JEQ | BPF_K, AF_UNIX, 0, 1));
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ERRNO | EACCES));
    add(&p, STMT(BPF_LD | BPF_W | BPF_ABS, OFF_NR));
    uint32_t inet[] = {AF_INET, AF_INET6};
    only_when(&p, SYS_socket, 0, inet, allow_inet ? 2 : 0);
    add(&p, STMT(BPF_RET | BPF_K, SECCOMP_RET_ALLOW));
    if (p.n >= 512) {
        snprintf(err, errlen, "the seccomp filter is too long");
        return -1;
    }
    struct sock_fprog prog = {.len = (unsigned short)p.n, .filter = p.f};
    if (syscall(SYS_seccomp, SECCOMP_SET_MODE_FILTER, 0, &prog) != 0) {
        snprintf(err, errlen, "seccomp(SET_MODE_FILTER): %s", strerror(errno));
        return -1;
    }
    return 0;
}

/* -- Landlock ------------------------------------------------------------------------ */

static uint64_t fs_rights(int abi) {
    uint64_t all = (1ull << 13) - 1; /* ABI 1 */
    if (abi >= 2) all |= FS_REFER;
    if (abi >= 3) all |= FS_TRUNCATE;
    if (abi >= 5) all |= FS_IOCTL_DEV;
    return all;
}

static int add_path(int ruleset, const char *path, uint64_t rights, int abi) {
    int fd = open(path, O_PATH | O_CLOEXEC);
    if (fd < 0) return 0; /* what is not there needs no rule */
    struct stat st;
    if (fstat(fd, &st) == 0 && !S_ISDIR(st.st_mode)) { /* a file takes file rights only */
        rights &= FS_EXECUTE | FS_WRITE_FILE | FS_READ_FILE | (abi >= 3 ? FS_TRUNCATE : 0) |
                  (abi >= 5 ? FS_IOCTL_DEV : 0);
    }
    struct ll_path pb = {.allowed = rights & fs_rights(abi), .parent_fd = fd};
    long r = syscall(LL_ADD, ruleset, LL_RULE_PATH, &pb, 0);
    int e = errno;
    close(fd);
    errno = e;
    return r == 0 ? 0 : -1;
}

int cosim_landlock_abi(void) {
    long abi = syscall(LL_CREATE, NULL, 0, LL_VERSION);
    return abi < 0 ? -errno : (int)abi;
}

static int install_landlock(const char *const *reads, int n_reads, const char *const *writes, int n_writes,
                            const int *ports, int n_ports, int allow_net, char *err, int errlen) {
    int abi = cosim_landlock_abi();
    if (abi < 1) {
        snprintf(err, errlen, "Landlock is not available (%s)", strerror(-abi));
        return -1;
    }
    struct ll_ruleset attr = {.fs = fs_rights(abi)};
    size_t size = sizeof attr.fs;
    if (abi >= 4) {
        attr.net = NET_BIND_TCP | NET_CONNECT_TCP;
        size += sizeof attr.net;
    }
    if (abi >= 6) {
        attr.scoped = SCOPE_ABSTRACT | SCOPE_SIGNAL;
        size += sizeof attr.scoped;
    }
    int rs = (int)syscall(LL_CREATE, &attr, size, 0);
    if (rs < 0) {
        snprintf(err, errlen, "landlock_create_ruleset: %s", strerror(errno));
        return -1;
    }
    const uint64_t read = FS_READ_FILE | FS_READ_DIR;
    for (int i = 0; i < n_reads; i++) {
        if (add_path(rs, reads[i], read, abi) != 0) {
            snprintf(err, errlen, "landlock_add_rule(read %s): %s", reads[i], strerror(errno));
            close(rs);
            return -1;
        }
    }
    for (int i = 0; i < n_writes; i++) { /* all but exec: the scratch folder, /dev/null */
        if (add_path(rs, writes[i], fs_rights(abi) & ~FS_EXECUTE, abi) != 0) {
            snprintf(err, errlen, "landlock_add_rule(write %s): %s", writes[i], strerror(errno));
            close(rs);
            return -1;
        }
    }
    if (abi >= 4 && allow_net) {
        for (int i = 0; i < n_ports; i++) {
            struct ll_port np = {.allowed = NET_CONNECT_TCP, .port = (uint64_t)ports[i]};
            if (syscall(LL_ADD, rs, LL_RULE_PORT, &np, 0) != 0) {
                snprintf(err, errlen, "landlock_add_rule(port %d): %s", ports[i], strerror(errno));
                close(rs);
                return -1;
            }
        }
    }
    if (syscall(LL_RESTRICT, rs, 0) != 0) {
        snprintf(err, errlen, "landlock_restrict_self: %s", strerror(errno));
        close(rs);
        return -1;
    }
    close(rs);
    return abi;
}

/* -- the sandbox ----------------------------------------------------------------------- */

/* Apply every layer; return the Landlock ABI in force (> 0), or -1 with `err` set. */
int cosim_sandbox_apply(const char *const *reads, int n_reads, const char *const *writes, int n_writes,
                        const int *ports, int n_ports, int allow_net, long memory_limit, int fd,
                        const double *t, char *err, int errlen) {
    report_fd = fd;
    time_ptr = t;
    struct rlimit core = {0, 0}, files = {256, 256};
    setrlimit(RLIMIT_CORE, &core);
    struct rlimit cur;
    if (getrlimit(RLIMIT_NOFILE, &cur) == 0 && cur.rlim_cur > files.rlim_cur) setrlimit(RLIMIT_NOFILE, &files);
    if (memory_limit > 0) {
        struct rlimit data = {(rlim_t)memory_limit, (rlim_t)memory_limit};
        if (setrlimit(RLIMIT_DATA, &data) != 0) {
            snprintf(err, errlen, "setrlimit(RLIMIT_DATA): %s", strerror(errno));
            return -1;
        }
        mem_limit_kb = memory_limit / 1024;
        mem_next_kb = mem_limit_kb / 2; /* report from half the limit on */
    }
    if (prctl(PR_SET_NO_NEW_PRIVS, 1, 0, 0, 0) != 0) {
        snprintf(err, errlen, "prctl(PR_SET_NO_NEW_PRIVS): %s", strerror(errno));
        return -1;
    }
    int abi = install_landlock(reads, n_reads, writes, n_writes, ports, n_ports, allow_net, err, errlen);
    if (abi < 0) return -1;
    if (install_seccomp(allow_net, err, errlen) != 0) return -1;
    active = 1;
    return abi;
}

/* -- reporting what the kernel refused (interposed libc functions) --------------------------- */

#define REAL(ret, name, ...) \
    static ret (*real_##name)(__VA_ARGS__); \
    if (!real_##name) real_##name = (ret(*)(__VA_ARGS__))dlsym(RTLD_NEXT, #name)

static void refused_path(const char *what, const char *path) {
    if (!active || (errno != EACCES && errno != EPERM && errno != EXDEV)) return;
    int saved = errno;
    char buf[232];
    snprintf(buf, sizeof buf, "%s %s", what, path ? path : "?");
    report(DENY_FILE, 0, buf);
    errno = saved;
}

static const char *mode_of(int flags) {
    return (flags & (O_WRONLY | O_RDWR | O_CREAT | O_TRUNC)) ? "write" : "read";
}

int open(const char *path, int flags, ...) {
    REAL(int, open, const char *, int, ...);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) { va_list ap; va_start(ap, flags); mode = va_arg(ap, mode_t); va_end(ap); }
    int r = real_open(path, flags, mode);
    if (r < 0) refused_path(mode_of(flags), path);
    return r;
}
int open64(const char *path, int flags, ...) {
    REAL(int, open64, const char *, int, ...);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) { va_list ap; va_start(ap, flags); mode = va_arg(ap, mode_t); va_end(ap); }
    int r = real_open64(path, flags, mode);
    if (r < 0) refused_path(mode_of(flags), path);
    return r;
}
int openat(int dir, const char *path, int flags, ...) {
    REAL(int, openat, int, const char *, int, ...);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) { va_list ap; va_start(ap, flags); mode = va_arg(ap, mode_t); va_end(ap); }
    int r = real_openat(dir, path, flags, mode);
    if (r < 0) refused_path(mode_of(flags), path);
    return r;
}
int openat64(int dir, const char *path, int flags, ...) {
    REAL(int, openat64, int, const char *, int, ...);
    mode_t mode = 0;
    if (flags & (O_CREAT | O_TMPFILE)) { va_list ap; va_start(ap, flags); mode = va_arg(ap, mode_t); va_end(ap); }
    int r = real_openat64(dir, path, flags, mode);
    if (r < 0) refused_path(mode_of(flags), path);
    return r;
}
FILE *fopen(const char *path, const char *mode) {
    REAL(FILE *, fopen, const char *, const char *);
    FILE *f = real_fopen(path, mode);
    if (!f) refused_path(mode && mode[0] == 'r' && !strchr(mode, '+') ? "read" : "write", path);
    return f;
}
FILE *fopen64(const char *path, const char *mode) {
    REAL(FILE *, fopen64, const char *, const char *);
    FILE *f = real_fopen64(path, mode);
    if (!f) refused_path(mode && mode[0] == 'r' && !strchr(mode, '+') ? "read" : "write", path);
    return f;
}
int creat(const char *path, mode_t mode) {
    REAL(int, creat, const char *, mode_t);
    int r = real_creat(path, mode);
    if (r < 0) refused_path("write", path);
    return r;
}
int mkdir(const char *path, mode_t mode) {
    REAL(int, mkdir, const char *, mode_t);
    int r = real_mkdir(path, mode);
    if (r < 0) refused_path("write", path);
    return r;
}
int unlink(const char *path) {
    REAL(int, unlink, const char *);
    int r = real_unlink(path);
    if (r < 0) refused_path("write", path);
    return r;
}
int rename(const char *a, const char *b) {
    REAL(int, rename, const char *, const char *);
    int r = real_rename(a, b);
    if (r < 0) refused_path("write", b);
    return r;
}
int connect(int fd, const struct sockaddr *addr, socklen_t len) {
    REAL(int, connect, int, const struct sockaddr *, socklen_t);
    int r = real_connect(fd, addr, len);
    if (r < 0 && active && (errno == EACCES || errno == EPERM)) {
        int saved = errno;
        report(DENY_CONNECT, 0, "connect");
        errno = saved;
    }
    return r;
}

/* a new process or program: refused by the filter (EPERM), reported here */
static void refused_act(const char *what, const char *detail) {
    if (!active) return;
    int saved = errno;
    char buf[232];
    snprintf(buf, sizeof buf, "%s", detail ? detail : "");
    report(DENY_SYSCALL, strcmp(what, "exec") == 0 ? SYS_execve : SYS_clone, buf);
    errno = saved;
}

pid_t fork(void) {
    REAL(pid_t, fork, void);
    pid_t r = real_fork();
    if (r < 0) refused_act("fork", "fork()");
    return r;
}
int system(const char *cmd) {
    REAL(int, system, const char *);
    if (active) { /* no shell: refused without trying (its child could not start anyway) */
        refused_act("exec", cmd);
        errno = EPERM;
        return -1;
    }
    return real_system(cmd);
}
FILE *popen(const char *cmd, const char *type) {
    REAL(FILE *, popen, const char *, const char *);
    if (active) {
        refused_act("exec", cmd);
        errno = EPERM;
        return NULL;
    }
    return real_popen(cmd, type);
}
int posix_spawn(pid_t *pid, const char *path, const void *fa, const void *at, char *const argv[], char *const envp[]) {
    REAL(int, posix_spawn, pid_t *, const char *, const void *, const void *, char *const[], char *const[]);
    int r = real_posix_spawn(pid, path, fa, at, argv, envp);
    if (r != 0) refused_act("exec", path);
    return r;
}
int posix_spawnp(pid_t *pid, const char *file, const void *fa, const void *at, char *const argv[], char *const envp[]) {
    REAL(int, posix_spawnp, pid_t *, const char *, const void *, const void *, char *const[], char *const[]);
    int r = real_posix_spawnp(pid, file, fa, at, argv, envp);
    if (r != 0) refused_act("exec", file);
    return r;
}
