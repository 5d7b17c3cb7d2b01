/*
 * cut_write.c - LD_PRELOAD: a SIGKILL that lands inside a write, as the kernel lets it land.
 *
 * The kernel copies a write(2) into a regular file page by page and checks for a fatal signal before
 * each page (and may hold the writer there while dirty pages are written back): a SIGKILL that arrives
 * then ends the write at a page boundary.  A write into a pipe of at most PIPE_BUF (4096) bytes is
 * taken whole or not at all; a longer one may be cut at 4096 bytes.  This library makes that happen at
 * a chosen moment: the CUT_AFTER-th write of a line (more than 64 bytes ending in a newline) into a
 * file named *.csv or into a pipe is cut where the kernel could cut it (a file: at the first page
 * boundary inside the write, if there is one; a pipe: nothing of a short write, 4096 bytes of a long
 * one), and the process kills itself with SIGKILL.  CUT_AFTER is taken out of the environment at load,
 * so that processes started by this one are not cut.
 */
#define _GNU_SOURCE
#include <dlfcn.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

static ssize_t (*real_write)(int, const void *, size_t);
static long cut_after = -1;
static long seen;

__attribute__((constructor)) static void cut_write_init(void)
{
    const char *value = getenv("CUT_AFTER");
    if (value != NULL) {
        cut_after = atol(value);
        unsetenv("CUT_AFTER");
    }
    *(void **)&real_write = dlsym(RTLD_NEXT, "write");
}

static int is_csv(int fd)
{
    char link[64], target[4096];
    snprintf(link, sizeof link, "/proc/self/fd/%d", fd);
    ssize_t n = readlink(link, target, sizeof target - 1);
    if (n < 4) return 0;
    target[n] = '\0';
    return strcmp(target + n - 4, ".csv") == 0;
}

ssize_t write(int fd, const void *buf, size_t n)
{
    if (cut_after >= 0 && n > 64 && ((const char *)buf)[n - 1] == '\n') {
        struct stat st;
        if (fstat(fd, &st) == 0 && ((S_ISREG(st.st_mode) && is_csv(fd)) || S_ISFIFO(st.st_mode))
                && ++seen > cut_after) {
            size_t keep = 0;
            if (S_ISREG(st.st_mode)) {
                off_t at = lseek(fd, 0, SEEK_END);
                keep = 4096 - (size_t)(at % 4096);
                if (keep >= n) return real_write(fd, buf, n);  /* within one page: never cut */
            } else if (n > 4096) {
                keep = 4096;
            }
            if (keep > 0) (void)real_write(fd, buf, keep);
            kill(getpid(), SIGKILL);
        }
    }
    return real_write(fd, buf, n);
}
