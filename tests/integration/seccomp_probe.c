// SPDX-License-Identifier: MIT
// The seccomp bridge's file semantics, as a program the preload cannot reach would meet them
// (built -static with glibc and with musl, and dynamically with raw system calls: see
// tests/integration/CMakeLists.txt). Talks to scenarios/md25_bench.toml's MD25 (0x58 on bus 1;
// register 13, the software revision, reads 1). Prints one line per check and exits 1 if any
// failed. Usage: seccomp_probe [child]  ("child": the exec'd child's part, see below).
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <poll.h>
#include <pthread.h>
#include <signal.h>
#include <stdio.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/sysmacros.h>
#include <sys/time.h>
#include <sys/uio.h>
#include <sys/wait.h>
#include <unistd.h>

#ifdef RAW_SYSCALLS
// Every device call as a raw system call: what Go, Rust's libc-free crates or hand-written
// syscall(2) code do. LD_PRELOAD never sees these.
#define OPEN(path, flags) ((int)syscall(SYS_openat, AT_FDCWD, path, flags, 0))
#define IOCTL(fd, req, arg) ((int)syscall(SYS_ioctl, fd, req, arg))
#define READ(fd, buf, n) ((int)syscall(SYS_read, fd, buf, n))
#define WRITE(fd, buf, n) ((int)syscall(SYS_write, fd, buf, n))
#define DUP(fd) ((int)syscall(SYS_dup, fd))
#else
#define OPEN(path, flags) open(path, flags)
#define IOCTL(fd, req, arg) ioctl(fd, req, arg)
#define READ(fd, buf, n) ((int)read(fd, buf, n))
#define WRITE(fd, buf, n) ((int)write(fd, buf, n))
#define DUP(fd) dup(fd)
#endif

static int failures = 0;

static void check(int ok, const char* name, const char* detail) {
  printf("%s %s%s%s\n", ok ? "ok" : "FAIL", name, ok || !detail[0] ? "" : ": ", ok ? "" : detail);
  fflush(stdout);
  if (!ok) failures++;
}

/// Register 13 of the MD25 through I2C_RDWR on `fd` (-1 with errno on failure).
static int revision_rdwr(int fd) {
  unsigned char reg = 13, value = 0;
  struct i2c_msg msgs[2] = {{.addr = 0x58, .flags = 0, .len = 1, .buf = &reg},
                            {.addr = 0x58, .flags = I2C_M_RD, .len = 1, .buf = &value}};
  struct i2c_rdwr_ioctl_data data = {.msgs = msgs, .nmsgs = 2};
  const int rc = IOCTL(fd, I2C_RDWR, &data);
  return rc == 2 ? value : -1;
}

/// Register 13 with write() then read() at the fd's I2C_SLAVE address.
static int revision_rw(int fd) {
  unsigned char reg = 13, value = 0;
  if (WRITE(fd, &reg, 1) != 1 || READ(fd, &value, 1) != 1) return -1;
  return value;
}

static void* thread_main(void* arg) {
  (void)arg;
  const int fd = OPEN("/dev/i2c-1", O_RDWR);
  long bad = fd < 0;
  for (int i = 0; i < 200 && !bad; i++) bad = revision_rdwr(fd) != 1;
  close(fd);
  return (void*)bad;
}

static volatile sig_atomic_t ticks = 0;
static void on_alarm(int sig) {
  (void)sig;
  ticks++;
}

/// N transfers with SIGALRM every 200 µs, its handler installed with `flags`.
static void under_signals(int fd, int flags, int* ok, int* eintr, int* other) {
  struct sigaction sa;
  memset(&sa, 0, sizeof sa);
  sa.sa_handler = on_alarm;
  sa.sa_flags = flags;
  sigaction(SIGALRM, &sa, NULL);
  struct itimerval t = {{0, 200}, {0, 200}};
  setitimer(ITIMER_REAL, &t, NULL);
  *ok = *eintr = *other = 0;
  for (int i = 0; i < 1000; i++) {
    const int v = revision_rdwr(fd);
    if (v == 1)
      ++*ok;
    else if (errno == EINTR)
      ++*eintr;
    else
      ++*other;
  }
  struct itimerval off = {{0, 0}, {0, 0}};
  setitimer(ITIMER_REAL, &off, NULL);
  signal(SIGALRM, SIG_DFL);
}

int main(int argc, char** argv) {
  char detail[160];
  if (argc > 1 && strcmp(argv[1], "child") == 0) {
    // The exec'd child: the filter and the bridge reach it too; its fd 3 is the parent's file.
    const int fd = OPEN("/dev/i2c-1", O_RDWR);
    const int ok = fd >= 0 && revision_rdwr(fd) == 1 && revision_rdwr(3) == 1;
    return ok ? 0 : 1;
  }

  const int fd = OPEN("/dev/i2c-1", O_RDWR);
  snprintf(detail, sizeof detail, "fd=%d errno=%s", fd, strerror(errno));
  check(fd >= 0, "open /dev/i2c-1", detail);
  if (fd < 0) return 1;

  struct stat st;
  const int s = fstat(fd, &st);
  snprintf(detail, sizeof detail, "rc=%d mode=%o rdev=%u:%u", s, (unsigned)st.st_mode,
           major(st.st_rdev), minor(st.st_rdev));
  check(s == 0 && S_ISCHR(st.st_mode) && major(st.st_rdev) == 89 && minor(st.st_rdev) == 1,
        "fstat: character device 89:1", detail);

  unsigned long funcs = 0;
  check(IOCTL(fd, I2C_FUNCS, &funcs) == 0 && (funcs & I2C_FUNC_I2C) != 0,
        "I2C_FUNCS has I2C_FUNC_I2C", "");
  check(revision_rdwr(fd) == 1, "I2C_RDWR: MD25 software revision 1", strerror(errno));
  check(IOCTL(fd, I2C_SLAVE, 0x58) == 0, "I2C_SLAVE 0x58", strerror(errno));
  check(revision_rw(fd) == 1, "write + read at the slave address", strerror(errno));

  // A bad pointer is the kernel's EFAULT, never a crash.
  errno = 0;
  const int bad = IOCTL(fd, I2C_RDWR, (void*)8);
  check(bad < 0 && errno == EFAULT, "I2C_RDWR with a bad pointer: EFAULT", strerror(errno));
  errno = 0;
  check(READ(fd, (void*)8, 1) < 0 && errno == EFAULT, "read into a bad pointer: EFAULT",
        strerror(errno));

  // At a page's edge (the bridge reads the program's memory a page at a time): the call's
  // structures in the last bytes of a page are read; an i2c_msg array running into an unmapped
  // page is EFAULT, as the kernel's copy_from_user says.
  {
    char* two = mmap(NULL, 8192, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    munmap(two + 4096, 4096);
    unsigned char* reg = (unsigned char*)two + 4096 - 2 * sizeof(struct i2c_msg) -
                         sizeof(struct i2c_rdwr_ioctl_data) - 1;
    unsigned char* value = (unsigned char*)two;
    *reg = 13;
    *value = 0;
    struct i2c_msg* msgs = (struct i2c_msg*)(two + 4096 - 2 * sizeof(struct i2c_msg));
    msgs[0] = (struct i2c_msg){.addr = 0x58, .flags = 0, .len = 1, .buf = reg};
    msgs[1] = (struct i2c_msg){.addr = 0x58, .flags = I2C_M_RD, .len = 1, .buf = value};
    struct i2c_rdwr_ioctl_data* data =
        (struct i2c_rdwr_ioctl_data*)(two + 4096 - 2 * sizeof(struct i2c_msg) - sizeof *data);
    data->msgs = msgs;
    data->nmsgs = 2;
    const int ok = IOCTL(fd, I2C_RDWR, data);
    snprintf(detail, sizeof detail, "rc=%d value=%u errno=%s", ok, *value, strerror(errno));
    check(ok == 2 && *value == 1, "I2C_RDWR with everything in a page's last bytes", detail);
    msgs = (struct i2c_msg*)(two + 4096 - sizeof(struct i2c_msg));  // the second one is unmapped
    msgs[0] = (struct i2c_msg){.addr = 0x58, .flags = 0, .len = 1, .buf = reg};
    data = (struct i2c_rdwr_ioctl_data*)(two + 64);
    data->msgs = msgs;
    data->nmsgs = 2;
    errno = 0;
    const int cut = IOCTL(fd, I2C_RDWR, data);
    check(cut < 0 && errno == EFAULT, "I2C_RDWR with its msgs running off the page: EFAULT",
          strerror(errno));
    munmap(two, 4096);
  }

  // dup shares the file, so its I2C_SLAVE address too.
  const int d = DUP(fd);
  check(d >= 0 && revision_rw(d) == 1, "dup: same file, same slave address", strerror(errno));
  close(fd);
  check(revision_rdwr(d) == 1, "the dup works after the original is closed", strerror(errno));
  const int e = fcntl(d, F_DUPFD_CLOEXEC, 10);
  check(e >= 10 && (fcntl(e, F_GETFD) & FD_CLOEXEC) != 0 && revision_rdwr(e) == 1,
        "fcntl F_DUPFD_CLOEXEC", strerror(errno));
  const int low = dup2(d, 50);
  check(low == 50 && revision_rdwr(50) == 1, "dup2 to fd 50: ioctl still served", strerror(errno));
  close(50);
  check(fstat(e, &st) == 0 && S_ISCHR(st.st_mode), "fstat of the F_DUPFD copy", "");

  struct pollfd p = {.fd = d, .events = POLLIN | POLLOUT};
  const int pr = poll(&p, 1, 0);
  check(pr == 1 && (p.revents & (POLLIN | POLLOUT)) == (POLLIN | POLLOUT),
        "poll: ready for reading and writing (as a file without a poll method)", "");

  errno = 0;
  check(OPEN("/dev/i2c-7", O_RDWR) < 0 && errno == ENOENT, "a bus the rig does not have: ENOENT",
        strerror(errno));
  errno = 0;
  check(OPEN("/dev/i2c-1", O_RDWR | O_CREAT | O_EXCL) < 0 && errno == EEXIST,
        "O_CREAT | O_EXCL: EEXIST", strerror(errno));
  // Every spelling of the device that the kernel would resolve to it is the device (never the
  // real machine's /dev/i2c-1): ., .., //, relative to a dirfd or the cwd, through a symlink.
  char link_path[64];
  snprintf(link_path, sizeof link_path, "/tmp/hil-seccomp-probe-link-%d", (int)getpid());
  unlink(link_path);
  const int linked = symlink("/dev/i2c-1", link_path) == 0;
  const char* spellings[] = {"/dev/./i2c-1", "//dev/i2c-1", "/dev//i2c-1", "/dev/../dev/i2c-1",
                             link_path};
  for (int i = 0; i < 5; i++) {
    const int s_fd = OPEN(spellings[i], O_RDWR);
    struct stat sst;
    const int ok =
        s_fd >= 0 && revision_rdwr(s_fd) == 1 && fstat(s_fd, &sst) == 0 && S_ISCHR(sst.st_mode);
    snprintf(detail, sizeof detail, "%s: fd=%d %s", spellings[i], s_fd, strerror(errno));
    check(ok && (i < 4 || linked), "another spelling of /dev/i2c-1 is the device", detail);
    if (s_fd >= 0) close(s_fd);
  }
  unlink(link_path);
  const int dev = open("/dev", O_RDONLY | O_DIRECTORY);
  const int rel = (int)syscall(SYS_openat, dev, "i2c-1", O_RDWR, 0);
  check(rel >= 0 && revision_rdwr(rel) == 1, "openat(fd of /dev, \"i2c-1\") is the device",
        strerror(errno));
  close(rel);
  close(dev);
  char cwd[512];
  if (getcwd(cwd, sizeof cwd) != NULL && chdir("/dev") == 0) {
    const int c_fd = OPEN("i2c-1", O_RDWR);
    check(c_fd >= 0 && revision_rdwr(c_fd) == 1, "i2c-1 relative to the cwd /dev is the device",
          strerror(errno));
    close(c_fd);
    if (chdir(cwd) != 0) return 1;
  }
  errno = 0;
  check(OPEN("/dev/i2c-1/", O_RDWR) < 0 && errno == ENOTDIR,
        "/dev/i2c-1/ (a trailing slash): ENOTDIR", strerror(errno));
  errno = 0;
  check(OPEN("/dev/./i2c-7", O_RDWR) < 0 && errno == ENOENT,
        "/dev/./i2c-7, a bus the rig does not have: ENOENT", strerror(errno));

  // What the bridge does not serve fails loudly, never succeeds in silence.
  unsigned char reg13 = 13, got = 0;
  struct iovec wv = {.iov_base = &reg13, .iov_len = 1}, rv = {.iov_base = &got, .iov_len = 1};
  check(writev(d, &wv, 1) == 1 && readv(d, &rv, 1) == 1 && got == 1,
        "writev + readv: one write/read per iovec", strerror(errno));
  errno = 0;
  check(pread(d, &got, 1, 0) < 0 && errno == ESPIPE, "pread: ESPIPE", strerror(errno));
  errno = 0;
  check(lseek(d, 0, SEEK_SET) < 0 && errno == ESPIPE, "lseek: ESPIPE", strerror(errno));
  errno = 0;
  check(fsync(d) < 0 && errno == EINVAL, "fsync: EINVAL", strerror(errno));
  const int low3 = dup2(d, 3);
  errno = 0;
  check(low3 == 3 && WRITE(3, &reg13, 1) < 0 && errno == EBADF,
        "write on a dup2 below 1000 fails (EBADF)", strerror(errno));
  close(3);
  char self_fd[64];
  snprintf(self_fd, sizeof self_fd, "/proc/self/fd/%d", d);
  const int reopened = open(self_fd, O_RDWR);
  const int reopened_ro = reopened >= 0 ? reopened : open(self_fd, O_RDONLY);
  errno = 0;
  check(reopened < 0 || (WRITE(reopened_ro, &reg13, 1) < 0),
        "a /proc/self/fd reopen cannot write in silence", strerror(errno));
  if (reopened_ro >= 0) close(reopened_ro);

  const int other = open("/proc/self/status", O_RDONLY);
  check(other >= 0 && other < 1000, "other files open natively", "");
  close(other);

  // Threads: each its own file, 200 transfers each, concurrently.
  pthread_t t[3];
  for (int i = 0; i < 3; i++) pthread_create(&t[i], NULL, thread_main, NULL);
  long bad_threads = 0;
  for (int i = 0; i < 3; i++) {
    void* r = NULL;
    pthread_join(t[i], &r);
    bad_threads += (long)r;
  }
  check(bad_threads == 0, "3 threads x 200 transfers", "");

  // A forked child uses the inherited file; an exec'd one opens its own and uses fd 3.
  const pid_t child = fork();
  if (child == 0) _exit(revision_rdwr(d) == 1 ? 0 : 1);
  int status = 0;
  waitpid(child, &status, 0);
  check(WIFEXITED(status) && WEXITSTATUS(status) == 0, "a forked child's transfers", "");
  const pid_t execd = fork();
  if (execd == 0) {
    dup2(d, 3);
    execl("/proc/self/exe", argv[0], "child", (char*)NULL);
    _exit(127);
  }
  waitpid(execd, &status, 0);
  check(WIFEXITED(status) && WEXITSTATUS(status) == 0, "an exec'd child's transfers", "");

  // Signals: with SA_RESTART every transfer completes; without, a transfer may fail with EINTR
  // (a signal in the moment before the supervisor takes the call), never anything else.
  int ok = 0, eintr = 0, errs = 0;
  under_signals(d, SA_RESTART, &ok, &eintr, &errs);
  snprintf(detail, sizeof detail, "%d ok, %d EINTR, %d other", ok, eintr, errs);
  check(ok == 1000, "1000 transfers under SIGALRM every 200 us (SA_RESTART)", detail);
  under_signals(d, 0, &ok, &eintr, &errs);
  snprintf(detail, sizeof detail, "%d ok, %d EINTR, %d other", ok, eintr, errs);
  check(errs == 0 && ok + eintr == 1000,
        "1000 transfers under SIGALRM every 200 us (no SA_RESTART)", detail);
  printf("signals: %s, %d ticks\n", detail, (int)ticks);

  close(d);
  close(e);
  return failures == 0 ? 0 : 1;
}
