/*
 * peak_rss REPORT CMD [ARGS...]: run CMD, write its peak resident set size
 * (kB; the largest of CMD and the processes it waited for) to the file
 * REPORT, and exit with CMD's status (128 + signal when killed).
 *
 * Why a program of its own: Linux carries a process's peak RSS across
 * exec, so a simulator started straight from the benchmark's Python reports
 * at least that Python's RSS (hundreds of MB with numpy loaded, against 2 MB
 * for a small simulator). Forked from this small program, CMD starts from
 * its RSS instead.
 */
#include <stdio.h>
#include <stdlib.h>
#include <sys/resource.h>
#include <sys/types.h>
#include <sys/wait.h>
#include <unistd.h>

int main(int argc, char **argv)
{
    if (argc < 3) {
        fprintf(stderr, "usage: peak_rss REPORT CMD [ARGS...]\n");
        return 127;
    }
    pid_t pid = fork();
    if (pid < 0) {
        perror("peak_rss: fork");
        return 127;
    }
    if (pid == 0) {
        execvp(argv[2], argv + 2);
        perror("peak_rss: exec");
        _exit(127);
    }
    int status;
    struct rusage usage;
    if (wait4(pid, &status, 0, &usage) < 0) {
        perror("peak_rss: wait4");
        return 127;
    }
    FILE *f = fopen(argv[1], "w");
    if (f) {
        fprintf(f, "%ld\n", usage.ru_maxrss);
        fclose(f);
    }
    return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}
