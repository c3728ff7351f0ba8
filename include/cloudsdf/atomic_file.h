#pragma once
// Write-to-temporary-then-rename, so that no reader ever sees a partial
// output file, and a failed or interrupted run leaves nothing behind.
//
// Temporaries are named so that a later run can tell them apart from
// everything else and tell whose they are:
//
//     .<stem>.cloudsdf-tmp.<host>.<pid>.<n><ext>      e.g. .p10a.cloudsdf-tmp.node7.21918.4.npz
//
// (<host>: the short host name, characters other than [A-Za-z0-9-] as '_';
// <n>: a per-process counter; the extension last, as some writers choose the
// format by it). libzip writes through its own "<temporary>.XXXXXX".
// A process killed with SIGKILL leaves them behind; removeStaleTemporaries
// removes those of named targets once their writer is gone.
#include <chrono>
#include <optional>
#include <set>
#include <string>
#include <vector>

namespace cloudsdf {

/// A temporary path beside `target` (same directory, so rename is atomic).
/// The temporary is removed on destruction unless commit() succeeded.
///
///     AtomicFile out("plant.vdb");
///     writeSomething(out.tempPath());
///     out.commit();                // rename over plant.vdb
///
/// An AtomicFile on a path that is itself the temporary of a live AtomicFile
/// of this process (a writer that is atomic on its own, called on another
/// writer's temporary) writes straight to it: tempPath() is the target,
/// commit() only checks that it was written, and the outer one renames and
/// cleans up. So temporaries never nest.
class AtomicFile {
public:
    /// @throw IoError if the target's directory does not exist or is not writable.
    explicit AtomicFile(std::string target);
    ~AtomicFile();
    AtomicFile(const AtomicFile&) = delete;
    AtomicFile& operator=(const AtomicFile&) = delete;

    const std::string& tempPath() const { return temp_; }
    const std::string& targetPath() const { return target_; }

    /// Rename the temporary onto the target. @throw IoError on failure.
    void commit();

private:
    std::string target_;
    std::string temp_;
    bool committed_ = false;
    bool passThrough_ = false;  ///< target_ is an outer AtomicFile's temporary
};

/// Before any work starts: each output (empty paths skipped) must be
/// writable where it is named (its directory exists and is writable, it is
/// not a directory), must not be one of `inputs` (compared by device and
/// inode, so other spellings and links of the same file count), and must not
/// be named twice. @throw IoError naming the output and the problem
void checkOutputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);

/// Create `dir` and its parents if missing. @throw IoError on failure.
void makeDirectories(const std::string& dir);

/// What a temporary's file name says about it.
struct TemporaryName {
    std::string target;  ///< file name of the target, e.g. "p10a.npz"
    std::string host;    ///< as in the name; "" for the old format
    long pid = 0;        ///< of the writer; 0 for the old format
    bool legacy = false; ///< the old ".<stem>.tmp<pid>_<n><ext>" format (cloudsdf <= 0.1.0), maybe nested
};

/// Parse a file name (no directory) as one of our temporaries, including
/// libzip's ".XXXXXX" on top; nullopt when it is not one.
std::optional<TemporaryName> parseTemporaryName(const std::string& fileName);

/// This machine's host name as temporaries carry it.
const std::string& temporaryHost();

/// Whether the temporary at `path` (named `name`) can no longer be written
/// by anyone: its writer is this host's process `pid` and that process is
/// gone (or is this process, which holds no such temporary), or the file
/// was last modified more than `bound` ago (other hosts, whose processes
/// cannot be looked up; the old format; a live pid that may be a reused one).
bool isStaleTemporary(const std::string& path, const TemporaryName& name,
                      std::chrono::seconds bound);

/// Remove, in `dir`, the stale temporaries (isStaleTemporary) of the targets
/// named in `targets` (file names); every other file is left alone, so are
/// the temporaries of live writers, e.g. another array task writing the same
/// directory. Returns the paths removed. A missing `dir` is not an error.
std::vector<std::string> removeStaleTemporaries(const std::string& dir,
                                                const std::set<std::string>& targets,
                                                std::chrono::seconds bound);

}  // namespace cloudsdf
