#pragma once
// cloudsdf-bench --peer: the speed targets of issue 12 as one table. For each
// cloud, `cloudsdf convert` as a user runs it (the binary beside the bench,
// its defaults, a whole process) and a peer's HPR loop on the same cloud
// (tools/bench/open3d_hpr.py: Open3D's 50 views, one hull each), in turn,
// pair after pair, so that both see the same machine in the same minutes
// (a busy host slows the two differently; docs/performance.md). Prints the
// medians, and the median of the pairs' ratios: convert's wall over the
// peer's loop alone (its reading and normalizing excluded).
//
//     build/cloudsdf-bench --peer tools/bench/open3d_hpr.py --pairs 5 \
//         --cloud ../shared/data/corn50/10.ply --mesh ../shared/data/meshes/spot.obj
#include <string>
#include <vector>

namespace cloudsdf::bench {

struct PeerSettings {
    std::string script;                    ///< the peer: prints "hpr_seconds S"
    std::string python = "/usr/bin/python3";  ///< Debian's, where python3-open3d installs
    std::string cloudsdf;                  ///< the cloudsdf binary to time
    int pairs = 5;
    bool json = false;  ///< one JSON object instead of the table: every pair's figures too
};

/// One cloud to compare: its label in the table and its file.
struct PeerCloud {
    std::string label, path;
};

/// Prints the table (or the JSON) on stdout. Returns 0, or 1 (with one line on stderr
/// naming the command and what failed) when a run fails.
int benchPeer(const std::vector<PeerCloud>& clouds, const PeerSettings& settings);

/// The cloudsdf binary beside the running program (/proc/self/exe's folder).
std::string cloudsdfBesideThis();

}  // namespace cloudsdf::bench
