// SPDX-License-Identifier: MIT
// What the kernel's i2c-dev and VFS answer, asked of the bridge: bad user pointers are EFAULT
// (never a crash), the file semantics of a character device 89:N, and closes the bridge does
// not see itself (fclose of an fdopen'ed stream, syscall(SYS_close), close_range, dup2 over the
// descriptor) that must leave a reused descriptor number a real file. Run through the bridge
// against scenarios/md25_bench.toml (an MD25 at 0x58 on bus 1, nothing on bus 7). Prints
// "ok NAME" / "not ok NAME: ..." and "N failure(s)"; exits 1 if any.
#define _GNU_SOURCE
#include <errno.h>
#include <fcntl.h>
#include <linux/i2c-dev.h>
#include <linux/i2c.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <sys/syscall.h>
#include <sys/sysmacros.h>
#include <unistd.h>

static int failures, checks;

static void expect_errno(const char* name, long r, int want) {
  ++checks;
  if (r == -1 && errno == want) {
    printf("ok %s\n", name);
  } else {
    ++failures;
    printf("not ok %s: returned %ld, errno %d (%s); want -1 with %s\n", name, r, errno,
           strerror(errno), strerror(want));
  }
}

static void expect(const char* name, int ok, const char* detail) {
  ++checks;
  if (ok)
    printf("ok %s\n", name);
  else {
    ++failures;
    printf("not ok %s: %s\n", name, detail);
  }
}

static int open_bus(int flags) {
  const int fd = open("/dev/i2c-1", flags);
  if (fd < 0) {
    perror("preload_probe: open /dev/i2c-1");
    exit(2);
  }
  if (ioctl(fd, I2C_SLAVE, 0x58) != 0) {
    perror("preload_probe: I2C_SLAVE");
    exit(2);
  }
  return fd;
}

/// A page that can be read but not written, and one that is not mapped at all.
static void* readonly_page(void) {
  void* p = mmap(NULL, 4096, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  memset(p, 0x0d, 4096);  // register 13 wherever a register number is read from it
  mprotect(p, 4096, PROT_READ);
  return p;
}
static void* unmapped_page(void) {
  void* p = mmap(NULL, 4096, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  ((char*)p)[0] = 1;  // touched (and so checked) before it goes away
  munmap(p, 4096);
  return p;
}

static void efault_cases(int fd) {
  void* const bad = (void*)8;
  unsigned char* const ro = readonly_page();
  void* const gone = unmapped_page();
  expect_errno("I2C_FUNCS_null", ioctl(fd, I2C_FUNCS, NULL), EFAULT);
  expect_errno("I2C_FUNCS_bad_pointer", ioctl(fd, I2C_FUNCS, bad), EFAULT);
  expect_errno("I2C_FUNCS_readonly_page", ioctl(fd, I2C_FUNCS, ro), EFAULT);
  expect_errno("I2C_FUNCS_unmapped_page", ioctl(fd, I2C_FUNCS, gone), EFAULT);

  unsigned char reg = 13, value = 0;
  struct i2c_msg msgs[2] = {{0x58, 0, 1, &reg}, {0x58, I2C_M_RD, 1, &value}};
  struct i2c_rdwr_ioctl_data rdwr = {msgs, 2};
  expect("I2C_RDWR_works", ioctl(fd, I2C_RDWR, &rdwr) == 2, "a good I2C_RDWR failed");
  expect_errno("I2C_RDWR_bad_argument", ioctl(fd, I2C_RDWR, bad), EFAULT);
  struct i2c_rdwr_ioctl_data bad_msgs = {(struct i2c_msg*)bad, 2};
  expect_errno("I2C_RDWR_bad_msgs_array", ioctl(fd, I2C_RDWR, &bad_msgs), EFAULT);
  struct i2c_rdwr_ioctl_data gone_msgs = {(struct i2c_msg*)gone, 1};
  expect_errno("I2C_RDWR_unmapped_msgs_array", ioctl(fd, I2C_RDWR, &gone_msgs), EFAULT);
  msgs[0].buf = bad;
  expect_errno("I2C_RDWR_bad_write_buffer", ioctl(fd, I2C_RDWR, &rdwr), EFAULT);
  msgs[0].buf = &reg;
  msgs[1].buf = bad;
  expect_errno("I2C_RDWR_bad_read_buffer", ioctl(fd, I2C_RDWR, &rdwr), EFAULT);
  msgs[1].buf = ro;
  expect_errno("I2C_RDWR_readonly_read_buffer", ioctl(fd, I2C_RDWR, &rdwr), EFAULT);
  msgs[1].buf = &value;

  union i2c_smbus_data data;
  struct i2c_smbus_ioctl_data smbus = {I2C_SMBUS_READ, 13, I2C_SMBUS_BYTE_DATA, &data};
  expect("I2C_SMBUS_works", ioctl(fd, I2C_SMBUS, &smbus) == 0, "a good SMBus read failed");
  expect_errno("I2C_SMBUS_bad_argument", ioctl(fd, I2C_SMBUS, bad), EFAULT);
  smbus.data = bad;
  expect_errno("I2C_SMBUS_read_bad_data", ioctl(fd, I2C_SMBUS, &smbus), EFAULT);
  smbus.data = (union i2c_smbus_data*)ro;
  expect_errno("I2C_SMBUS_read_readonly_data", ioctl(fd, I2C_SMBUS, &smbus), EFAULT);
  struct i2c_smbus_ioctl_data word = {I2C_SMBUS_WRITE, 14, I2C_SMBUS_WORD_DATA, bad};
  expect_errno("I2C_SMBUS_write_bad_data", ioctl(fd, I2C_SMBUS, &word), EFAULT);
  struct i2c_smbus_ioctl_data block = {I2C_SMBUS_WRITE, 14, I2C_SMBUS_I2C_BLOCK_DATA, gone};
  expect_errno("I2C_SMBUS_block_write_unmapped_data", ioctl(fd, I2C_SMBUS, &block), EFAULT);

  expect_errno("read_bad_buffer", read(fd, bad, 4), EFAULT);
  expect_errno("read_readonly_buffer", read(fd, ro, 4), EFAULT);
  expect_errno("write_bad_buffer", write(fd, bad, 2), EFAULT);
  expect_errno("write_unmapped_buffer", write(fd, gone, 2), EFAULT);
  expect_errno("open_bad_path", open((const char*)bad, O_RDWR), EFAULT);
  struct stat st;
  expect_errno("stat_bad_path", stat((const char*)bad, &st), EFAULT);
}

static void file_semantics(void) {
  const int wo = open_bus(O_WRONLY);
  char buf[4];
  expect_errno("read_on_a_write_only_fd", read(wo, buf, 1), EBADF);
  close(wo);
  const int ro = open_bus(O_RDONLY);
  expect_errno("write_on_a_read_only_fd", write(ro, "\x0d", 1), EBADF);
  expect("F_GETFL_read_only", (fcntl(ro, F_GETFL) & O_ACCMODE) == O_RDONLY, "not O_RDONLY");
  close(ro);

  const int fd = open_bus(O_RDWR);
  const int fl = fcntl(fd, F_GETFL);
  expect("F_GETFL_read_write_and_largefile", (fl & O_ACCMODE) == O_RDWR && (fl & 0100000) != 0,
         "not O_RDWR|O_LARGEFILE");
  int one = 1;
  expect("FIONBIO_is_the_vfs",
         ioctl(fd, FIONBIO, &one) == 0 && (fcntl(fd, F_GETFL) & O_NONBLOCK) != 0,
         "FIONBIO did not set O_NONBLOCK");
  expect("FIOCLEX_is_the_vfs", ioctl(fd, FIOCLEX) == 0 && (fcntl(fd, F_GETFD) & FD_CLOEXEC) != 0,
         "FIOCLEX did not set FD_CLOEXEC");
  struct stat st;
  expect("fstat_char_device_89_1",
         fstat(fd, &st) == 0 && S_ISCHR(st.st_mode) && major(st.st_rdev) == 89 &&
             minor(st.st_rdev) == 1,
         "not a character device 89:1");
  expect("stat_char_device_89_1",
         stat("/dev/i2c-1", &st) == 0 && S_ISCHR(st.st_mode) && major(st.st_rdev) == 89,
         "stat does not see /dev/i2c-1 as 89:1");
  struct statx sx;
  expect("statx_empty_path",
         statx(fd, "", AT_EMPTY_PATH, STATX_BASIC_STATS, &sx) == 0 && S_ISCHR(sx.stx_mode) &&
             sx.stx_rdev_major == 89 && sx.stx_rdev_minor == 1,
         "statx(fd, \"\", AT_EMPTY_PATH) is not 89:1");
  expect("access_rw", access("/dev/i2c-1", R_OK | W_OK) == 0, "access(/dev/i2c-1) failed");
  expect_errno("access_undeclared_bus", access("/dev/i2c-7", F_OK), ENOENT);
  expect_errno("open_leading_zero", open("/dev/i2c-01", O_RDWR), ENOENT);
  // A bus the rig does not declare does not exist under the bridge, even where the machine has
  // one (test_preload.py makes a /dev/i2c-9 when it can): the controller never reaches real
  // hardware it was not given.
  expect_errno("open_undeclared_bus", open("/dev/i2c-9", O_RDWR), ENOENT);
  // An alias in /dev (test_preload.py makes /dev/hil-probe-imu -> i2c-1 when it can) is the bus.
  if (access("/dev/hil-probe-imu", F_OK) == 0 || errno != ENOENT) {
    const int alias = open("/dev/hil-probe-imu", O_RDWR);
    expect(
        "open_alias_in_dev",
        alias >= 0 && fstat(alias, &st) == 0 && major(st.st_rdev) == 89 && minor(st.st_rdev) == 1,
        "/dev/hil-probe-imu (-> i2c-1) is not the bus");
    if (alias >= 0) close(alias);
  }
  expect_errno("stat_undeclared_bus", stat("/dev/i2c-9", &st), ENOENT);
  errno = 0;
  expect("fopen_undeclared_bus", fopen("/dev/i2c-9", "r+") == NULL && errno == ENOENT,
         "fopen(/dev/i2c-9) is not ENOENT");
  expect_errno("open_create_exclusive", open("/dev/i2c-1", O_RDWR | O_CREAT | O_EXCL, 0600),
               EEXIST);
  const int slashes = open("/dev//./i2c-1", O_RDWR);
  expect("open_path_with_extra_slashes",
         slashes >= 0 && fstat(slashes, &st) == 0 && major(st.st_rdev) == 89,
         "/dev//./i2c-1 is not the bus");
  close(slashes);
  // Spellings outside /dev that reach the bus: a leading //, a symbolic link anywhere; lstat and
  // O_NOFOLLOW look at the link itself. An ordinary file stays what it is.
  const int dbl = open("//dev/i2c-1", O_RDWR);
  expect("open_double_leading_slash", dbl >= 0 && fstat(dbl, &st) == 0 && major(st.st_rdev) == 89,
         "//dev/i2c-1 is not the bus");
  if (dbl >= 0) close(dbl);
  char link[64];
  snprintf(link, sizeof link, "/tmp/hil-probe-link-%d", (int)getpid());
  unlink(link);
  const int linked = symlink("/dev/i2c-1", link) == 0;
  expect("symlink_made", linked, strerror(errno));
  const int via = open(link, O_RDWR);
  expect("open_symlink_outside_dev",
         via >= 0 && fstat(via, &st) == 0 && major(st.st_rdev) == 89 && minor(st.st_rdev) == 1,
         "a link to /dev/i2c-1 in /tmp is not the bus");
  if (via >= 0) close(via);
  expect("stat_symlink_outside_dev",
         stat(link, &st) == 0 && S_ISCHR(st.st_mode) && major(st.st_rdev) == 89,
         "stat of the link is not the bus");
  expect("lstat_symlink_is_the_link", lstat(link, &st) == 0 && S_ISLNK(st.st_mode),
         "lstat of the link is not a link");
  expect_errno("open_symlink_nofollow", open(link, O_RDWR | O_NOFOLLOW), ELOOP);
  expect("access_symlink_outside_dev", access(link, R_OK | W_OK) == 0, "access of the link failed");
  FILE* lf = fopen(link, "r+");
  expect("fopen_symlink_outside_dev", lf != NULL, "fopen of the link failed");
  if (lf != NULL) fclose(lf);
  unlink(link);
  const int other = open("/proc/self/status", O_RDONLY);
  expect("open_an_ordinary_file", other >= 0 && fstat(other, &st) == 0 && S_ISREG(st.st_mode),
         "/proc/self/status is not a regular file");
  if (other >= 0) close(other);
  const int dev = open("/dev", O_RDONLY | O_DIRECTORY);
  const int rel = openat(dev, "i2c-1", O_RDWR);
  expect("openat_relative_to_dev", rel >= 0 && fstat(rel, &st) == 0 && major(st.st_rdev) == 89,
         "openat(/dev fd, \"i2c-1\") is not the bus");
  close(rel);
  close(dev);

  FILE* f = fopen("/dev/i2c-1", "r+");
  int revision = -1;
  if (f != NULL && ioctl(fileno(f), I2C_SLAVE, 0x58) == 0) {
    setvbuf(f, NULL, _IONBF, 0);
    unsigned char r = 13, v = 0;
    if (fwrite(&r, 1, 1, f) == 1 && fread(&v, 1, 1, f) == 1) revision = v;
  }
  expect("fopen_is_a_stream_over_the_device", revision >= 0,
         "fopen/fwrite/fread on /dev/i2c-1 failed");
  if (f != NULL) fclose(f);
  close(fd);
}

/// The file at `path` was opened as number `real`; it must be `fd`, and a write to `fd` must
/// reach the file (not an emulated device's stale session).
static void expect_real_file(const char* name, int fd, int real, const char* path) {
  const ssize_t n = write(fd, "abc", 3);
  struct stat st;
  stat(path, &st);
  char detail[160];
  snprintf(detail, sizeof detail,
           "the file got number %d (the bus had %d), write returned %zd, the file has %lld bytes",
           real, fd, n, (long long)st.st_size);
  expect(name, real == fd && n == 3 && st.st_size == 3, detail);
}

/// After the emulated file behind a number is closed in a way the bridge must notice, the same
/// number opened as a real file must be that file.
static void reuse(const char* name, void (*close_it)(int)) {
  const int fd = open_bus(O_RDWR);
  close_it(fd);
  char path[] = "/tmp/hil-preload-probe-XXXXXX";
  const int real = mkstemp(path);  // the lowest free number: the one just closed
  expect_real_file(name, fd, real, path);
  close(real);
  unlink(path);
}
static void by_fclose_of_fdopen(int fd) { fclose(fdopen(fd, "r+")); }
static void by_raw_syscall(int fd) { syscall(SYS_close, fd); }
static void by_close_range(int fd) { syscall(SYS_close_range, fd, fd, 0); }
static void by_close_range_libc(int fd) { close_range(fd, fd, 0); }

static void dup2_over(void) {
  const int fd = open_bus(O_RDWR);
  char path[] = "/tmp/hil-preload-probe-XXXXXX";
  const int real = mkstemp(path);
  dup2(real, fd);  // the bus number is now the file
  const ssize_t n = write(fd, "abc", 3);
  struct stat st;
  fstat(real, &st);
  expect("dup2_over_the_bus_fd", n == 3 && st.st_size == 3, "the write did not reach the file");
  close(fd);
  close(real);
  unlink(path);
}

/// The new image after exec: the O_CLOEXEC bus fd `fd` is gone, and the number, given to a real
/// file again, is that file.
static void after_exec(int fd) {
  expect("exec_closes_a_cloexec_bus_fd", fcntl(fd, F_GETFD) == -1 && errno == EBADF,
         "the bus fd survived exec");
  char path[] = "/tmp/hil-preload-probe-XXXXXX";
  int fds[64], k = 0, real = -1;
  real = mkstemp(path);
  while (real >= 0 && real < fd && k < 64) {  // lower numbers freed by exec too: fill them
    fds[k++] = real;
    real = open(path, O_RDWR);
  }
  expect_real_file("reuse_after_exec", fd, real, path);
  while (k > 0) close(fds[--k]);
  close(real);
  unlink(path);
}

int main(int argc, char** argv) {
  setvbuf(stdout, NULL, _IOLBF, 0);
  if (argc == 5 && strcmp(argv[1], "--after-exec") == 0) {
    checks = atoi(argv[3]);
    failures = atoi(argv[4]);
    after_exec(atoi(argv[2]));
    printf("%d check(s), %d failure(s)\n", checks, failures);
    return failures == 0 ? 0 : 1;
  }
  const int fd = open_bus(O_RDWR);
  efault_cases(fd);
  close(fd);
  file_semantics();
  reuse("reuse_after_fclose_of_fdopen", by_fclose_of_fdopen);
  reuse("reuse_after_syscall_close", by_raw_syscall);
  reuse("reuse_after_syscall_close_range", by_close_range);
  reuse("reuse_after_close_range", by_close_range_libc);
  dup2_over();
  // An exec closes an O_CLOEXEC bus fd without a close() the bridge sees: the next image checks.
  const int bus = open_bus(O_RDWR | O_CLOEXEC);
  char n[16], c[16], f[16];
  snprintf(n, sizeof n, "%d", bus);
  snprintf(c, sizeof c, "%d", checks);
  snprintf(f, sizeof f, "%d", failures);
  char* const again[] = {argv[0], "--after-exec", n, c, f, NULL};
  execv("/proc/self/exe", again);
  perror("preload_probe: execv");
  return 2;
}
