#include "heap.h"

#include <malloc.h>
#include <sys/prctl.h>

namespace cloudsdf::cli {

void prepareHeap() {
    mallopt(M_MMAP_THRESHOLD, 32 << 20);  // glibc's maximum: larger blocks come from the heap
    mallopt(M_TRIM_THRESHOLD, 1 << 30);   // and freed ones stay there
    mallopt(M_ARENA_MAX, 1);              // one heap for all threads
    prctl(PR_SET_THP_DISABLE, 1, 0, 0, 0);  // may fail (kernels before 3.15): fine
}

}  // namespace cloudsdf::cli
