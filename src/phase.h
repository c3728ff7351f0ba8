#pragma once
// Private to the library: a stage's named phases. Each is named to the
// interrupter (the command's progress line, the bench's timings), and the
// parallel ones poll it between chunks.
#include "cloudsdf/error.h"

#include <openvdb/util/NullInterrupter.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <atomic>
#include <cstddef>

namespace cloudsdf {

/// body(begin, end) over [0, n) in parallel chunks of `grain`.
/// @throw Interrupted
template <class Body>
void parallelPhase(openvdb::util::NullInterrupter* interrupter, const char* name, std::size_t n,
                   std::size_t grain, const Body& body) {
    if (interrupter) interrupter->start(name);
    std::atomic<bool> cancelled{false};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
        if (cancelled || (interrupter && interrupter->wasInterrupted(int(100.0 * double(r.begin()) / double(n))))) {
            cancelled = true;
            return;
        }
        body(r.begin(), r.end());
    });
    if (interrupter) interrupter->end();
    if (cancelled) throw Interrupted();
}

/// body() as one phase (serial work: index builds, copies); its result.
template <class Body>
auto serialPhase(openvdb::util::NullInterrupter* interrupter, const char* name, const Body& body) {
    if (interrupter) interrupter->start(name);
    struct End {
        openvdb::util::NullInterrupter* i;
        ~End() { if (i) i->end(); }
    } end{interrupter};
    return body();
}

}  // namespace cloudsdf
