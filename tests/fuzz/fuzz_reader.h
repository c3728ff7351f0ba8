#pragma once
// One libFuzzer harness per reader (tests/fuzz/README.md). A reader may
// refuse its input only with InputError or IoError; anything else (a crash,
// a sanitizer report, another exception, a hang, running out of memory) is a
// finding.
#include <cloudsdf/error.h>

#include <cstddef>
#include <cstdint>
#include <string_view>

#define CLOUDSDF_FUZZ_READER(READ)                                               \
    extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {   \
        const std::string_view bytes(reinterpret_cast<const char*>(data), size); \
        try {                                                                    \
            READ(bytes);                                                         \
        } catch (const cloudsdf::InputError&) {                                  \
        } catch (const cloudsdf::IoError&) {                                     \
        }                                                                        \
        return 0;                                                                \
    }
