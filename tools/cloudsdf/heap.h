#pragma once
// The C heap set up for cloudsdf's stages (used by the cloudsdf command and
// its benchmark, which times what the command does).

namespace cloudsdf::cli {

/// Every stage allocates arrays the size of the cloud, the band or the
/// mesh, frees them and allocates the next; on a VM each fresh 4 KiB page
/// costs a fault, about a tenth of `area`'s time on Corn50. So: freed
/// memory stays in the heap for the next array, all threads share one heap
/// (so the worker threads reuse it too), and its first `reserveMiB` MiB are
/// advised as transparent huge pages (512 times fewer faults; nothing
/// happens where the kernel offers none). The reserve is virtual: pages
/// count towards memory only once used. Measured in docs/performance.md.
void prepareHeap(unsigned reserveMiB = 240);

}  // namespace cloudsdf::cli
