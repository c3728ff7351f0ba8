#pragma once
// The C heap set up for cloudsdf's stages (used by the cloudsdf command and
// its benchmark, which times what the command does).

namespace cloudsdf::cli {

/// Every stage allocates arrays the size of the cloud, the band or the
/// mesh, frees them and allocates the next; on a VM each fresh page costs a
/// fault. So: freed memory stays in the heap for the next array, and all
/// threads share one heap (so the worker threads reuse it too). Transparent
/// huge pages are off for the process (and what it starts): on the 2-core Firecracker VMs we
/// measure on, a huge page's first touch cost more than the 512 small
/// faults it saves (spot 100k convert: 0.40 -> 0.15 s of system time, wall
/// 0.85x; docs/performance.md, Session 26).
void prepareHeap();

}  // namespace cloudsdf::cli
