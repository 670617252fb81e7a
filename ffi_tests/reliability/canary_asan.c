/* Proves AddressSanitizer is active: a one-byte heap overflow that ASan must report (the harness
   expects a non-zero exit and "AddressSanitizer: heap-buffer-overflow" on stderr). Also calls into
   libkps so the sanitizer runtime and the library load together. */
#include "kps.h"
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
int main(int argc, char **argv) {
    volatile size_t n = 16 + (size_t)(argc > 100);
    char *p = (char *)malloc(n);
    (void)argv;
    printf("kps %s\n", kps_version_string());
    memset(p, 'x', n);
    p[n] = '\0'; /* one past the end */
    printf("%c\n", p[0]);
    free(p);
    return 0;
}
