#pragma once
// Write-to-temporary-then-rename, so that no reader ever sees a partial
// output file, and a failed or interrupted run leaves nothing behind.
#include <string>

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

/// Create `dir` and its parents if missing. @throw IoError on failure.
void makeDirectories(const std::string& dir);

}  // namespace cloudsdf
