/* Proves valgrind memcheck is effective with the harness's options: an invalid read one past a heap
   block and a definitely lost block, which valgrind --error-exitcode=1 --leak-check=full
   --errors-for-leak-kinds=definite must turn into exit status 1. */
#include "kps.h"
#include <stdio.h>
#include <stdlib.h>
int main(int argc, char **argv) {
    volatile size_t n = 8 + (size_t)(argc > 100);
    int *p = (int *)malloc(n * sizeof(int));
    int *lost = (int *)malloc(100);
    int i, s = 0;
    (void)argv;
    printf("kps %s\n", kps_version_string());
    for (i = 0; i < (int)n; i++) p[i] = i;
    s = p[n]; /* invalid read */
    lost[0] = s;
    lost = NULL; /* definitely lost */
    printf("%d\n", s > 1000000 ? 1 : 0);
    free(p);
    return 0;
}
