#pragma once
// Typed errors of the cloudsdf library. The library throws these and never
// prints or exits; the CLI turns them into one line on stderr and an exit code.
#include <stdexcept>
#include <string>

namespace cloudsdf {

/// Base of every error the library throws.
class Error : public std::runtime_error {
public:
    using std::runtime_error::runtime_error;
};

/// A file could not be opened, read, written or renamed.
class IoError : public Error {
public:
    using Error::Error;
};

/// A file was read but its contents are malformed, truncated or unusable
/// (NaN coordinates, lying header, no points, a degenerate cloud ...).
class InputError : public Error {
public:
    using Error::Error;
};

/// A parameter is out of its valid range.
class ValueError : public Error {
public:
    using Error::Error;
};

/// The work was cancelled through an interrupter.
class Interrupted : public Error {
public:
    Interrupted() : Error("interrupted") {}
};

}  // namespace cloudsdf
