#include "heap.h"

#include <malloc.h>
#include <sys/mman.h>

#include <cstdint>
#include <cstdlib>
#include <vector>

namespace cloudsdf::cli {

void prepareHeap(unsigned reserveMiB) {
    constexpr std::size_t kBlock = 30u << 20;     // below the largest mmap threshold: from the heap
    mallopt(M_MMAP_THRESHOLD, 32 << 20);          // glibc's maximum: larger blocks come from the heap
    mallopt(M_TRIM_THRESHOLD, 1 << 30);           // and freed ones stay there
    mallopt(M_ARENA_MAX, 1);                      // one heap for all threads
    constexpr std::uintptr_t kHuge = 2u << 20;
    std::vector<void*> held;
    for (std::size_t reserved = 0; reserved < (std::size_t(reserveMiB) << 20); reserved += kBlock) {
        void* block = std::malloc(kBlock);
        if (!block) break;
        held.push_back(block);
        const std::uintptr_t begin = (reinterpret_cast<std::uintptr_t>(block) + kHuge - 1) & ~(kHuge - 1);
        const std::uintptr_t end = (reinterpret_cast<std::uintptr_t>(block) + kBlock) & ~(kHuge - 1);
        if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);  // may fail: fine
    }
    for (void* block : held) std::free(block);
}

}  // namespace cloudsdf::cli
