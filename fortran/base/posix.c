/* posix: the few POSIX calls Fortran lacks, for base/file_utils.f90, base/signals.f90 and
 * base/memory.f90: directory creation and listing, removal of one file, an exclusive
 * lock, isatty, SIGXFSZ ignored (so that a file-size limit makes a write fail instead of
 * killing the run), and the C library's threshold for mapping large blocks fixed. No
 * shell is involved. */
#include <signal.h>
#include <dirent.h>
#include <errno.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>
#ifdef __GLIBC__
#include <malloc.h>
#endif

/* glibc serves blocks of at least `bytes` by mmap and returns them to the system when
 * freed. Fixing the threshold turns off glibc's own rule, which raises it to the size of
 * every large block freed, so that later transients of that size come from the heap and
 * stay resident after their release. 1 when set, 0 where the C library has no such knob */
int tdek_fix_mmap_threshold(long bytes)
{
#ifdef __GLIBC__
    return mallopt(M_MMAP_THRESHOLD, (int)bytes) == 1;
#else
    (void)bytes;
    return 0;
#endif
}

/* mkdir -p: 0 on success (or when the directory exists), else errno */
int tdek_make_directory(const char *path)
{
    char buf[4096];
    size_t n = strlen(path);
    if (n == 0 || n >= sizeof buf) return ENAMETOOLONG;
    memcpy(buf, path, n + 1);
    for (size_t k = 1; k <= n; ++k) {
        if (buf[k] == '/' || buf[k] == '\0') {
            char saved = buf[k];
            buf[k] = '\0';
            if (mkdir(buf, 0777) != 0 && errno != EEXIST) return errno;
            buf[k] = saved;
        }
    }
    struct stat st;
    if (stat(path, &st) != 0) return errno;
    return S_ISDIR(st.st_mode) ? 0 : ENOTDIR;
}

/* the names in a directory (without . and ..), separated by '\n', into buf of size cap;
 * returns the number of bytes needed (> cap: call again with more), or -1 if it cannot
 * be opened (absent, not a directory, no permission) */
long tdek_list_directory(const char *path, char *buf, long cap)
{
    DIR *dir = opendir(path);
    if (dir == NULL) return -1;
    long used = 0;
    struct dirent *entry;
    while ((entry = readdir(dir)) != NULL) {
        if (strcmp(entry->d_name, ".") == 0 || strcmp(entry->d_name, "..") == 0) continue;
        long len = (long)strlen(entry->d_name);
        if (used + len + 1 <= cap) {
            memcpy(buf + used, entry->d_name, (size_t)len);
            buf[used + len] = '\n';
        }
        used += len + 1;
    }
    closedir(dir);
    return used;
}

/* unlink(2): 0 or errno */
int tdek_remove_file(const char *path)
{
    return unlink(path) == 0 ? 0 : errno;
}

/* an exclusive advisory lock (flock) on lock_path, held until the process exits (the
 * kernel releases it then, so a killed run leaves no stale lock). create: make the file
 * if absent. Returns the descriptor (>= 0, to keep open), -1 when another process holds
 * it (*holder: its pid from the file, or 0), -2 when the file is absent and create is 0,
 * -3 on any other error. The holder's pid is written into the file. */
#include <fcntl.h>
#include <stdio.h>
#include <stdlib.h>
#include <sys/file.h>

int tdek_lock_file(const char *lock_path, int create, long *holder)
{
    *holder = 0;
    int fd = open(lock_path, O_RDWR | (create ? O_CREAT : 0), 0644);
    if (fd < 0) return errno == ENOENT ? -2 : -3;
    if (flock(fd, LOCK_EX | LOCK_NB) != 0) {
        char buf[32] = {0};
        if (errno == EWOULDBLOCK) {
            ssize_t got = pread(fd, buf, sizeof buf - 1, 0);
            if (got > 0) *holder = strtol(buf, NULL, 10);
            close(fd);
            return -1;
        }
        close(fd);
        return -3;
    }
    char text[32];
    int len = snprintf(text, sizeof text, "%ld\n", (long)getpid());
    if (ftruncate(fd, 0) != 0 || pwrite(fd, text, (size_t)len, 0) != len) {
        close(fd);
        return -3;
    }
    return fd;
}

/* isatty(3) of a descriptor: 1 or 0 */
int tdek_isatty(int fd)
{
    return isatty(fd);
}

/* a write past the file-size limit (ulimit -f) then fails with EFBIG, which the writers
 * report, instead of killing the process */
void tdek_ignore_file_size_signal(void)
{
    signal(SIGXFSZ, SIG_IGN);
}

/* _exit(2): end the process without the exit handlers. After a failed write (a full disk)
 * the HDF5 library's own exit handler can crash on the file it could not close; every
 * file tdek keeps is complete by then (a failed one was removed), so nothing is lost. */
void tdek_exit_now(int status)
{
    fflush(NULL);
    _exit(status);
}
