/*
 * python_find.c - finding a usable Python in a host that runs none (a C host).
 *
 * Usable: CPython 3.9 to 3.13 with its shared libpython, able to import numpy.  Candidates, in
 * this order (the first usable one is taken):
 *   1. $BICYCLE_FMU_PYTHON, when set: the only candidate;
 *   2. $VIRTUAL_ENV/bin/python, then $CONDA_PREFIX/bin/python;
 *   3. on PATH, directory by directory: python3, then python3.13 down to python3.9; a pyenv shim
 *      runs the version pyenv selects, and where that fails the shim's pyenv root's
 *      versions/<newest first>/bin/python3 are tried next;
 *   4. the Python that built the FMU (never required).
 * Each candidate is probed by running it once (python -E -c, 20-30 milliseconds, nothing imported
 * but sysconfig, PYTHON* variables ignored as by the interpreter the front starts): it names its real
 * executable, version, prefixes, the folder of its libpython and whether numpy can be found.  A
 * probe has PROBE_SECONDS, the whole search PROBE_BUDGET_SECONDS (a candidate that hangs costs no
 * more); what is not a regular executable file is not run.  A virtual environment whose base
 * libpython and numpy are where a CPython build's venv keeps them is taken without running it.
 * Every candidate passed over gets its reason, and the message for "none found" ends with the fix
 * for the nearest miss.
 */
#include "front.h"

#include <dirent.h>
#include <errno.h>
#include <fcntl.h>
#include <limits.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>

extern char **environ;

#define MAX_CANDIDATES 48
#define PROBE_SECONDS 2.0         /* a Python answers in well under 0.1 s */
#define PROBE_BUDGET_SECONDS 6.0  /* all probes of one search together */
#define PROBE_MARK "bicycle-fmu-probe 2"

/* runs on any Python 3; prints one field a line (not looking in the current folder, as the front's
   interpreter does not) */
static const char PROBE_CODE[] =
    "import sys\n"
    "sys.path[:] = [p for p in sys.path if p not in ('', '.')]\n"
    "try:\n"
    "    import sysconfig; v = sysconfig.get_config_var\n"
    "except Exception:\n"
    "    v = lambda k: None\n"
    "try:\n"
    "    import importlib.util; n = 1 if importlib.util.find_spec('numpy') else 0\n"
    "except Exception:\n"
    "    n = 0\n"
    "f = lambda x: '' if x is None else str(x).replace('\\n', ' ')\n"
    "sys.stdout.write('\\n'.join(['" PROBE_MARK "', f(sys.executable), sys.implementation.name,\n"
    "    '%d.%d.%d' % sys.version_info[:3], f(v('LIBDIR')), f(v('INSTSONAME')), f(v('LDLIBRARY')),\n"
    "    f(v('MULTIARCH')), f(sys.base_prefix), f(sys.base_exec_prefix), str(n), '']))\n";

enum { F_MARK, F_EXECUTABLE, F_IMPLEMENTATION, F_VERSION, F_LIBDIR, F_INSTSONAME, F_LDLIBRARY, F_MULTIARCH,
       F_BASE_PREFIX, F_BASE_EXEC_PREFIX, F_NUMPY, N_FIELDS };

/* how near a candidate came: the fix for the nearest miss ends the message */
enum { MISS_NONE, MISS_NOT_PYTHON, MISS_VERSION, MISS_SHARED, MISS_NUMPY };

typedef struct {
    int rank;
    char exe[PATH_MAX];
    char version[32];
} miss;

typedef struct {
    char label[PATH_MAX + 64]; /* how the message names it */
    char path[PATH_MAX];       /* what is run */
} candidate;

typedef struct {
    candidate list[MAX_CANDIDATES];
    int n;
    char seen[MAX_CANDIDATES][PATH_MAX]; /* real paths already listed */
    int n_seen;
    char pyenv_roots[4][PATH_MAX]; /* roots whose versions/ were added */
    int n_roots;
} candidates;

/* -- candidates ---------------------------------------------------------------------------- */

/* Why `path` cannot be run as a program, or NULL where it is a regular executable file: anything
   else is neither run nor read (a FIFO would block the reader, a directory fail). */
static const char *not_runnable(const char *path)
{
    struct stat st;
    if (stat(path, &st) != 0) return "not found";
    if (S_ISDIR(st.st_mode)) return "a directory, not an executable file";
    if (S_ISFIFO(st.st_mode)) return "a FIFO, not an executable file";
    if (!S_ISREG(st.st_mode)) return "not a regular file";
    if (access(path, X_OK) != 0) return "not executable (no permission to run it)";
    return NULL;
}

static int executable_file(const char *path)
{
    return not_runnable(path) == NULL;
}

/* Whether something (a file, a folder, a link) is at `path`. */
static int exists(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0;
}

/* Whether `path` is the interpreter of a virtual environment (pyvenv.cfg beside it or one up):
   such a link must not be taken for the interpreter it points to, whose packages differ. */
static int in_venv(const char *path)
{
    char dir[PATH_MAX], cfg[PATH_MAX + 16];
    snprintf(dir, sizeof dir, "%s", path);
    for (int up = 0; up < 2; up++) {
        char *slash = strrchr(dir, '/');
        if (!slash) return 0;
        *slash = '\0';
        snprintf(cfg, sizeof cfg, "%s/pyvenv.cfg", dir);
        if (is_file(cfg)) return 1;
    }
    return 0;
}

/* Two names of one interpreter are one candidate: the same real file, and for a virtual environment's
   links also the same folder (the venv is where the link is, not where it points). */
static void candidate_key(const char *path, char *key, size_t size)
{
    char real[PATH_MAX], folder[PATH_MAX], real_folder[PATH_MAX];
    if (!realpath(path, real)) {
        snprintf(key, size, "%s", path);
        return;
    }
    if (!in_venv(path)) {
        snprintf(key, size, "%s", real);
        return;
    }
    snprintf(folder, sizeof folder, "%s", path);
    char *slash = strrchr(folder, '/');
    if (slash) *slash = '\0';
    if (!realpath(folder, real_folder)) snprintf(real_folder, sizeof real_folder, "%s", folder);
    snprintf(key, size, "%s|%s", real_folder, real);
}

static void add(candidates *cs, const char *label, const char *path)
{
    char key[PATH_MAX];
    if (cs->n >= MAX_CANDIDATES) return;
    candidate_key(path, key, sizeof key);
    for (int i = 0; i < cs->n_seen; i++) {
        if (strcmp(cs->seen[i], key) == 0) return;
    }
    if (cs->n_seen < MAX_CANDIDATES) snprintf(cs->seen[cs->n_seen++], PATH_MAX, "%s", key);
    snprintf(cs->list[cs->n].label, sizeof cs->list[cs->n].label, "%s", label);
    snprintf(cs->list[cs->n].path, sizeof cs->list[cs->n].path, "%s", path);
    cs->n++;
}

/* The PYENV_ROOT a pyenv shim (a shell script) exports, or "" if `path` is no shim. */
static void pyenv_root_of(const char *path, char *root, size_t size)
{
    root[0] = '\0';
    char text[2048];
    if (read_regular(path, text, sizeof text) < 0) return;
    if (strncmp(text, "#!", 2) != 0 || !strstr(text, "pyenv")) return;
    const char *p = strstr(text, "PYENV_ROOT=\"");
    if (!p) return;
    p += strlen("PYENV_ROOT=\"");
    size_t len = strcspn(p, "\"\n");
    if (len > 0 && len < size) snprintf(root, size, "%.*s", (int)len, p);
}

static int newer_first(const void *a, const void *b)
{
    int ma = 0, na = 0, pa = 0, mb = 0, nb = 0, pb = 0;
    sscanf(*(char *const *)a, "%d.%d.%d", &ma, &na, &pa);
    sscanf(*(char *const *)b, "%d.%d.%d", &mb, &nb, &pb);
    if (ma != mb) return mb - ma;
    if (na != nb) return nb - na;
    return pb - pa;
}

/* After a shim: its pyenv root's installed versions, newest first. */
static void add_pyenv_versions(candidates *cs, const char *root)
{
    for (int i = 0; i < cs->n_roots; i++) {
        if (strcmp(cs->pyenv_roots[i], root) == 0) return;
    }
    if (cs->n_roots < 4) snprintf(cs->pyenv_roots[cs->n_roots++], PATH_MAX, "%s", root);
    char folder[PATH_MAX + 16];
    snprintf(folder, sizeof folder, "%s/versions", root);
    DIR *d = opendir(folder);
    if (!d) return;
    char *names[64];
    int n = 0;
    for (struct dirent *e = readdir(d); e && n < 64; e = readdir(d)) {
        if (e->d_name[0] >= '0' && e->d_name[0] <= '9') names[n++] = strdup(e->d_name);
    }
    closedir(d);
    qsort(names, (size_t)n, sizeof names[0], newer_first);
    for (int i = 0; i < n; i++) {
        if (names[i]) {
            char path[PATH_MAX], label[PATH_MAX + 64];
            snprintf(path, sizeof path, "%s/%s/bin/python3", folder, names[i]);
            snprintf(label, sizeof label, "pyenv: %s", path);
            if (executable_file(path)) add(cs, label, path);
        }
        free(names[i]);
    }
}

static void gather(candidates *cs, int *only_chosen)
{
    *only_chosen = 0;
    char label[PATH_MAX + 64], path[PATH_MAX + 32];
    const char *chosen = getenv("BICYCLE_FMU_PYTHON");
    if (chosen && *chosen) {
        snprintf(label, sizeof label, "BICYCLE_FMU_PYTHON=%s", chosen);
        add(cs, label, chosen);
        *only_chosen = 1;
        return;
    }
    static const char *const envs[] = {"VIRTUAL_ENV", "CONDA_PREFIX"};
    for (size_t i = 0; i < 2; i++) {
        const char *prefix = getenv(envs[i]);
        if (!prefix || !*prefix) continue;
        snprintf(path, sizeof path, "%s/bin/python", prefix);
        snprintf(label, sizeof label, "%s: %s", envs[i], path);
        add(cs, label, path);
    }
    const char *p = getenv("PATH");
    while (p && *p) {
        size_t len = strcspn(p, ":");
        if (len > 0 && len < PATH_MAX - 16) { /* anything by these names: what is no program is named */
            snprintf(path, sizeof path, "%.*s/python3", (int)len, p);
            if (exists(path)) add(cs, path, path);
            for (int minor = FRONT_PYTHON_MAX_MINOR; minor >= FRONT_PYTHON_MIN_MINOR; minor--) {
                snprintf(path, sizeof path, "%.*s/python3.%d", (int)len, p, minor);
                if (exists(path)) add(cs, path, path);
            }
        }
        p += len;
        if (*p == ':') p++;
    }
}

/* -- the probe ----------------------------------------------------------------------------- */

static double now(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* Run `exe -E -c PROBE_CODE` until `deadline` at the latest (then its process group is killed); its
   stdout in `out`, the end of its stderr in `err`; 0 if it ran. */
static int run_probe(const char *exe, double deadline, char *out, size_t out_size, char *err, size_t err_size,
                     char *why, size_t why_size)
{
    int o[2], e[2];
    out[0] = err[0] = '\0';
    if (pipe(o) != 0) {
        snprintf(why, why_size, "cannot run it (pipe: %s)", strerror(errno));
        return -1;
    }
    if (pipe(e) != 0) {
        close(o[0]);
        close(o[1]);
        snprintf(why, why_size, "cannot run it (pipe: %s)", strerror(errno));
        return -1;
    }
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_adddup2(&actions, o[1], 1);
    posix_spawn_file_actions_adddup2(&actions, e[1], 2);
    posix_spawn_file_actions_addclose(&actions, o[0]);
    posix_spawn_file_actions_addclose(&actions, e[0]);
    posix_spawnattr_t attributes; /* a process group of its own: whatever it starts is killed with it */
    posix_spawnattr_init(&attributes);
    sigset_t none;
    sigemptyset(&none);
    posix_spawnattr_setsigmask(&attributes, &none);
    posix_spawnattr_setpgroup(&attributes, 0);
    posix_spawnattr_setflags(&attributes, POSIX_SPAWN_SETPGROUP | POSIX_SPAWN_SETSIGMASK);
    char *const argv[] = {(char *)exe, "-E", "-c", (char *)PROBE_CODE, NULL};
    pid_t pid;
    int spawned = posix_spawn(&pid, exe, &actions, &attributes, argv, environ);
    posix_spawn_file_actions_destroy(&actions);
    posix_spawnattr_destroy(&attributes);
    close(o[1]);
    close(e[1]);
    if (spawned != 0) {
        close(o[0]);
        close(e[0]);
        snprintf(why, why_size, "cannot run it (%s)", strerror(spawned));
        return -1;
    }
    double started = now();
    size_t n_out = 0, n_err = 0;
    int open_fds = 2;
    struct pollfd fds[2] = {{o[0], POLLIN, 0}, {e[0], POLLIN, 0}};
    while (open_fds > 0) {
        int left = (int)((deadline - now()) * 1000.0);
        int ready = left > 0 ? poll(fds, 2, left) : 0;
        if (ready < 0 && errno == EINTR) continue;
        if (ready <= 0) break;
        for (int i = 0; i < 2; i++) {
            if (fds[i].fd < 0 || !(fds[i].revents & (POLLIN | POLLHUP | POLLERR))) continue;
            char chunk[1024];
            ssize_t got = read(fds[i].fd, chunk, sizeof chunk);
            if (got <= 0) {
                close(fds[i].fd);
                fds[i].fd = -1;
                open_fds--;
                continue;
            }
            char *buf = i == 0 ? out : err;
            size_t *used = i == 0 ? &n_out : &n_err;
            size_t size = i == 0 ? out_size : err_size;
            for (ssize_t k = 0; k < got; k++) {
                if (*used + 1 < size) buf[(*used)++] = chunk[k];
                else if (i == 1) { /* keep the end of stderr */
                    memmove(buf, buf + 1, size - 2);
                    buf[size - 2] = chunk[k];
                }
            }
            buf[*used] = '\0';
        }
    }
    for (int i = 0; i < 2; i++) {
        if (fds[i].fd >= 0) close(fds[i].fd);
    }
    int status = 0;
    for (;;) { /* the output is complete: wait for the process to end, within the deadline */
        pid_t done = waitpid(pid, &status, WNOHANG);
        if (done == pid || (done < 0 && errno != EINTR)) break;
        if (now() > deadline) {
            kill(-pid, SIGKILL);
            waitpid(pid, &status, 0);
            snprintf(why, why_size, "did not answer the probe within %.1f s", now() - started);
            return -1;
        }
        struct timespec pause = {0, 1000000};
        nanosleep(&pause, NULL);
    }
    return 0;
}

/* The line of `text` (a program's stderr) that says most: a traceback's last, else the first. */
static void telling_line(const char *text, char *line, size_t size)
{
    line[0] = '\0';
    const char *start = text;
    while (*start == '\n' || *start == ' ') start++;
    if (strncmp(start, "Traceback", 9) == 0) {
        for (const char *p = start; *p; p++) {
            if (*p == '\n' && p[1] && p[1] != '\n') start = p + 1;
        }
    }
    size_t len = strcspn(start, "\n");
    snprintf(line, size, "%.*s", (int)(len > 200 ? 200 : len), start);
}

static int first_file(char *lib, size_t size, const char *const *tries, int n)
{
    for (int i = 0; i < n; i++) {
        if (tries[i][0] && is_file(tries[i])) {
            snprintf(lib, size, "%s", tries[i]);
            return 1;
        }
    }
    return 0;
}

/* A virtual environment's interpreter whose pyvenv.cfg, base libpython and numpy are where a venv of a
   CPython build keeps them: usable without running it (it saves the probe's 20-30 ms).  0 when anything
   is elsewhere: the probe then decides. */
static int quick_venv(const char *path, python_choice *choice)
{
    char root[PATH_MAX], cfg[PATH_MAX + 16];
    snprintf(root, sizeof root, "%s", path);
    for (int up = 0; up < 2; up++) { /* <venv>/bin/python -> <venv> */
        char *slash = strrchr(root, '/');
        if (!slash) return 0;
        *slash = '\0';
    }
    snprintf(cfg, sizeof cfg, "%s/pyvenv.cfg", root);
    char text[4 * PATH_MAX], home[PATH_MAX] = "", version[32] = "";
    if (read_regular(cfg, text, sizeof text) < 0) return 0;
    char *save = NULL;
    for (char *line = strtok_r(text, "\n", &save); line; line = strtok_r(NULL, "\n", &save)) {
        char key[32], value[PATH_MAX];
        if (sscanf(line, " %31[a-z_] = %4095[^\r\n]", key, value) != 2) continue;
        if (strcmp(key, "home") == 0) snprintf(home, sizeof home, "%s", value);
        else if (strcmp(key, "version_info") == 0 || (strcmp(key, "version") == 0 && !version[0]))
            snprintf(version, sizeof version, "%s", value);
    }
    int major = 0, minor = 0;
    if (!home[0] || sscanf(version, "%d.%d", &major, &minor) != 2 || major != 3 ||
        minor < FRONT_PYTHON_MIN_MINOR || minor > FRONT_PYTHON_MAX_MINOR)
        return 0;
    char lib[2 * PATH_MAX], numpy[2 * PATH_MAX];
    snprintf(lib, sizeof lib, "%s/../lib/libpython3.%d.so.1.0", home, minor);
    snprintf(numpy, sizeof numpy, "%s/lib/python3.%d/site-packages/numpy/__init__.py", root, minor);
    char base[PATH_MAX + 8];
    snprintf(base, sizeof base, "%s/..", home); /* home is the base interpreter's folder, <prefix>/bin */
    if (!is_file(lib) || !is_file(numpy) || !realpath(lib, choice->lib) || !realpath(base, choice->home))
        return 0;
    snprintf(choice->exe, sizeof choice->exe, "%s", path);
    snprintf(choice->version, sizeof choice->version, "%s", version);
    return 1;
}

/* Probe one candidate, running it until `deadline` at the latest: 1 if usable (choice set), else 0
   with `why` and `m` set. */
static int probe(const char *path, double deadline, python_choice *choice, miss *m, char *why, size_t why_size)
{
    m->rank = MISS_NONE;
    m->exe[0] = m->version[0] = '\0';
    const char *not_a_program = not_runnable(path);
    if (not_a_program) {
        snprintf(why, why_size, "%s", not_a_program);
        return 0;
    }
    if (in_venv(path) && quick_venv(path, choice)) return 1;
    if (now() >= deadline) {
        snprintf(why, why_size, "not run: the search had spent its %.0f s on the candidates before",
                 PROBE_BUDGET_SECONDS);
        return 0;
    }
    char out[8 * PATH_MAX], err[512];
    if (run_probe(path, deadline, out, sizeof out, err, sizeof err, why, why_size) != 0) {
        m->rank = MISS_NOT_PYTHON;
        return 0;
    }
    char *field[N_FIELDS] = {0};
    int n = 0;
    for (char *line = out; *line && n < N_FIELDS; n++) { /* one field a line; a field may be empty */
        field[n] = line;
        char *end = strchr(line, '\n');
        if (!end) {
            n++;
            break;
        }
        *end = '\0';
        line = end + 1;
    }
    if (n < 4 || strcmp(field[F_MARK], PROBE_MARK) != 0) {
        char line[256];
        telling_line(err, line, sizeof line);
        snprintf(why, why_size, "not a Python 3 that runs%s%s", line[0] ? ": " : "", line);
        m->rank = MISS_NOT_PYTHON;
        return 0;
    }
    const char *exe = field[F_EXECUTABLE];
    snprintf(m->exe, sizeof m->exe, "%s", exe && *exe ? exe : path);
    snprintf(m->version, sizeof m->version, "%s", field[F_VERSION]);
    if (strcmp(field[F_IMPLEMENTATION], "cpython") != 0) {
        snprintf(why, why_size, "%s %s, not CPython", field[F_IMPLEMENTATION], field[F_VERSION]);
        m->rank = MISS_NOT_PYTHON;
        return 0;
    }
    int major = 0, minor = 0;
    sscanf(field[F_VERSION], "%d.%d", &major, &minor);
    if (major != 3 || minor < FRONT_PYTHON_MIN_MINOR || minor > FRONT_PYTHON_MAX_MINOR) {
        snprintf(why, why_size, "CPython %s (this FMU needs 3.%d to 3.%d)", field[F_VERSION],
                 FRONT_PYTHON_MIN_MINOR, FRONT_PYTHON_MAX_MINOR);
        m->rank = MISS_VERSION;
        return 0;
    }
    if (n < N_FIELDS) {
        snprintf(why, why_size, "CPython %s gave an incomplete answer to the probe", field[F_VERSION]);
        m->rank = MISS_NOT_PYTHON;
        return 0;
    }
    const char *libdir = field[F_LIBDIR], *soname = field[F_INSTSONAME], *ldlib = field[F_LDLIBRARY];
    const char *arch = field[F_MULTIARCH], *base = field[F_BASE_PREFIX];
    char t[6][2 * PATH_MAX];
    snprintf(t[0], sizeof t[0], "%s/%s", libdir, soname);
    snprintf(t[1], sizeof t[1], "%s/%s", libdir, strstr(ldlib, ".so") ? ldlib : "-");
    snprintf(t[2], sizeof t[2], "%s/%s/%s", libdir, arch, soname);
    snprintf(t[3], sizeof t[3], "%s/lib/%s", base, soname);
    snprintf(t[4], sizeof t[4], "%s/libpython%d.%d.so.1.0", libdir, major, minor); /* a static build's */
    snprintf(t[5], sizeof t[5], "%s/%s/libpython%d.%d.so.1.0", libdir, arch, major, minor);
    const char *tries[6] = {t[0], t[1], t[2], t[3], t[4], t[5]};
    if (!strstr(soname, ".so")) tries[0] = tries[2] = tries[3] = "";
    if (!first_file(choice->lib, sizeof choice->lib, tries, 6)) {
        snprintf(why, why_size, "CPython %s without a shared libpython (no libpython%d.%d.so.1.0 in %s)",
                 field[F_VERSION], major, minor, libdir);
        m->rank = MISS_SHARED;
        return 0;
    }
    if (strcmp(field[F_NUMPY], "1") != 0) {
        const char *path_set = getenv("PYTHONPATH");
        snprintf(why, why_size, "CPython %s without numpy%s", field[F_VERSION], path_set && *path_set ?
                 " (PYTHONPATH is not read: the FMU's Python starts without the PYTHON* variables)" : "");
        m->rank = MISS_NUMPY;
        return 0;
    }
    snprintf(choice->exe, sizeof choice->exe, "%s", m->exe);
    snprintf(choice->version, sizeof choice->version, "%s", field[F_VERSION]);
    if (strcmp(base, field[F_BASE_EXEC_PREFIX]) == 0) snprintf(choice->home, sizeof choice->home, "%s", base);
    else snprintf(choice->home, sizeof choice->home, "%s:%s", base, field[F_BASE_EXEC_PREFIX]);
    return 1;
}

/* -- the rule ------------------------------------------------------------------------------ */

static void fix_for(const miss *m, int only_chosen, char *fix, size_t size)
{
    int minor = 0;
    sscanf(m->version, "3.%d", &minor);
    switch (m->rank) {
    case MISS_NUMPY:
        snprintf(fix, size, "%s -m pip install numpy%s", m->exe,
                 strncmp(m->exe, "/usr/bin/", 9) == 0 ? " (Debian: apt install python3-numpy)" : "");
        break;
    case MISS_SHARED:
        snprintf(fix, size, "install the shared libpython of %s (Debian: apt install libpython3.%d; pyenv: "
                 "env PYTHON_CONFIGURE_OPTS=--enable-shared pyenv install 3.%d)", m->exe, minor, minor);
        break;
    case MISS_VERSION:
        snprintf(fix, size, "install CPython 3.%d to 3.%d (with numpy)", FRONT_PYTHON_MIN_MINOR,
                 FRONT_PYTHON_MAX_MINOR);
        break;
    default:
        snprintf(fix, size, "install CPython 3.%d to 3.%d with numpy", FRONT_PYTHON_MIN_MINOR,
                 FRONT_PYTHON_MAX_MINOR);
        break;
    }
    if (!only_chosen) append(fix, size, ", or set BICYCLE_FMU_PYTHON to a Python with numpy");
    else append(fix, size, ", or set BICYCLE_FMU_PYTHON to another Python (or unset it)");
}

int find_python(python_choice *choice, char *problem, size_t size)
{
    candidates *cs = calloc(1, sizeof *cs);
    if (!cs) {
        snprintf(problem, size, "out of memory while looking for a Python");
        return 0;
    }
    int only_chosen;
    gather(cs, &only_chosen);
    char *looked = calloc(1, size);
    miss nearest = {MISS_NONE, "", ""};
    int found = 0;
    int built_added = only_chosen; /* the building Python: the last candidate, after any a shim added */
    double budget_end = now() + PROBE_BUDGET_SECONDS;
    for (int i = 0; looked && !found; i++) {
        if (i == cs->n && !built_added) {
            built_added = 1;
            char label[PATH_MAX + 64];
            snprintf(label, sizeof label, "the Python that built the FMU: %s", FRONT_BUILD_PYTHON);
            add(cs, label, FRONT_BUILD_PYTHON);
        }
        if (i >= cs->n) break;
        char why[PATH_MAX + 256], root[PATH_MAX];
        miss m;
        double deadline = now() + PROBE_SECONDS;
        if (probe(cs->list[i].path, deadline < budget_end ? deadline : budget_end, choice, &m, why, sizeof why)) {
            found = 1;
            break;
        }
        append(looked, size, "%s%s (%s)", looked[0] ? "; " : "", cs->list[i].label, why);
        if (m.rank > nearest.rank) nearest = m;
        pyenv_root_of(cs->list[i].path, root, sizeof root);
        if (root[0]) add_pyenv_versions(cs, root); /* a shim that did not give a usable Python */
    }
    if (!found) {
        char fix[2 * PATH_MAX];
        fix_for(&nearest, only_chosen, fix, sizeof fix);
        snprintf(problem, size, "no usable Python (CPython 3.%d to 3.%d with its shared libpython and numpy) "
                 "was found; looked at: %s. Fix: %s", FRONT_PYTHON_MIN_MINOR, FRONT_PYTHON_MAX_MINOR,
                 looked && looked[0] ? looked : "nothing (PATH is empty)", fix);
    }
    free(looked);
    free(cs);
    return found;
}
