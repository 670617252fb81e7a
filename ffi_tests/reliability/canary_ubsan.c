/* Proves UndefinedBehaviorSanitizer is active: a signed overflow that UBSan must report and, with
   UBSAN_OPTIONS=halt_on_error=1, stop on. */
#include "kps.h"
#include <limits.h>
#include <stdio.h>
int main(int argc, char **argv) {
    volatile int x = INT_MAX - 1 + (argc > 100);
    (void)argv;
    printf("kps %s\n", kps_version_string());
    x = x + 2; /* signed integer overflow */
    printf("%d\n", x);
    return 0;
}
