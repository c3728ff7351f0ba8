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

namespace cloudsdf::detail {

/// Names a phase to the interrupter for as long as it lives.
class PhaseScope {
public:
    PhaseScope(openvdb::util::NullInterrupter* interrupter, const char* name) : interrupter_(interrupter) {
        if (interrupter_) interrupter_->start(name);
    }
    ~PhaseScope() {
        if (interrupter_) interrupter_->end();
    }
    PhaseScope(const PhaseScope&) = delete;
    PhaseScope& operator=(const PhaseScope&) = delete;

private:
    openvdb::util::NullInterrupter* interrupter_;
};

/// body(begin, end) over [0, n) in parallel chunks of `grain`, polling the
/// interrupter before each chunk; `percent`: tell it the share done (false:
/// -1, inside a phase that reports its own). The share counts the chunks
/// finished, not where a chunk starts: threads work on distant parts of
/// the range at once, and a progress line fed their starts jumped back and
/// forth (95%, 98%, 95% ...).
/// @throw Interrupted
template <class Body>
void parallelPolled(openvdb::util::NullInterrupter* interrupter, std::size_t n, std::size_t grain,
                    bool percent, const Body& body) {
    std::atomic<bool> cancelled{false};
    std::atomic<std::size_t> done{0};
    tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, grain), [&](const tbb::blocked_range<std::size_t>& r) {
        if (cancelled) return;
        if (interrupter && interrupter->wasInterrupted(percent ? int(100.0 * double(done.load()) / double(n)) : -1)) {
            cancelled = true;
            return;
        }
        body(r.begin(), r.end());
        done += r.size();
    });
    if (cancelled) throw Interrupted();
}

/// body(begin, end) over [0, n) in parallel chunks of `grain`, as the phase
/// `name`. @throw Interrupted
template <class Body>
void parallelPhase(openvdb::util::NullInterrupter* interrupter, const char* name, std::size_t n,
                   std::size_t grain, const Body& body) {
    const PhaseScope phase(interrupter, name);
    parallelPolled(interrupter, n, grain, true, body);
}

/// body() as one phase (serial work: index builds, copies); its result.
template <class Body>
auto serialPhase(openvdb::util::NullInterrupter* interrupter, const char* name, const Body& body) {
    const PhaseScope phase(interrupter, name);
    return body();
}

}  // namespace cloudsdf::detail
