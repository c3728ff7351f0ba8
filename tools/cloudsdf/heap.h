#pragma once
// The C heap set up for cloudsdf's stages (used by the cloudsdf command and
// its benchmark, which times what the command does).

namespace cloudsdf::cli {

/// Every stage allocates arrays the size of the cloud, the band or the
/// mesh, frees them and allocates the next; on a VM each fresh page costs a
/// fault. So: freed memory stays in the heap for the next array, and all
/// threads share one heap (so the worker threads reuse it too). Transparent
/// huge pages are off for the process (and what it starts). On the 2-core
/// VMs we measure on, which way pays depends on the VM's memory history: a
/// huge page's first touch cost more than the 512 small faults it saves in
/// session 26 (spot 100k convert 0.85x wall without them), less in session
/// 27 (0.95x with them), as a huge page on memory the guest has never used
/// costs 25 times one it has (docs/performance.md, Sessions 26 and 27).
void prepareHeap();

}  // namespace cloudsdf::cli
