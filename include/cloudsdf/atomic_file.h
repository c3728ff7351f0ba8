#pragma once
// Write-to-temporary-then-rename, so that no reader ever sees a partial
// output file, and a failed or interrupted run leaves nothing behind.
#include <string>
#include <vector>

namespace cloudsdf {

/// A temporary path beside `target` (same directory, so rename is atomic).
/// The temporary is removed on destruction unless commit() succeeded.
///
///     AtomicFile out("plant.vdb");
///     writeSomething(out.tempPath());
///     out.commit();                // rename over plant.vdb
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
};

/// Before any work starts: each output (empty paths skipped) must be
/// writable where it is named (its directory exists and is writable, it is
/// not a directory), must not be one of `inputs` (compared by device and
/// inode, so other spellings and links of the same file count), and must not
/// be named twice. @throw IoError naming the output and the problem
void checkOutputs(const std::vector<std::string>& inputs, const std::vector<std::string>& outputs);

/// Create `dir` and its parents if missing. @throw IoError on failure.
void makeDirectories(const std::string& dir);

}  // namespace cloudsdf
