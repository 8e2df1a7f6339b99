// Little-endian binary writing and bounds-checked reading, for checkpoints. A reader never
// reads past its end: a truncated or corrupted file is CAC_ERR_FORMAT, never a crash.
#ifndef CAC_CORE_SERIALIZE_H
#define CAC_CORE_SERIALIZE_H

#include <cstddef>
#include <cstdint>
#include <cstring>
#include <string>
#include <vector>

#include "core/common/error.h"

namespace cac {

uint32_t crc32(const uint8_t *data, size_t size);

class ByteWriter {
  public:
    explicit ByteWriter(std::vector<uint8_t> &out) : out_(out) {}
    void raw(const void *p, size_t n) {
        const uint8_t *b = static_cast<const uint8_t *>(p);
        out_.insert(out_.end(), b, b + n);
    }
    // The library targets little-endian hosts (x86-64, AArch64); the file records it.
    template <class T>
    void pod(const T &v) {
        raw(&v, sizeof v);
    }
    void u64(uint64_t v) { pod(v); }
    void str(const std::string &s) {
        u64(s.size());
        raw(s.data(), s.size());
    }
    template <class T, class Alloc>
    void vec(const std::vector<T, Alloc> &v) {
        u64(v.size());
        raw(v.data(), v.size() * sizeof(T));
    }

  private:
    std::vector<uint8_t> &out_;
};

class ByteReader {
  public:
    ByteReader(const uint8_t *data, size_t size) : p_(data), end_(data + size) {}
    void raw(void *dst, size_t n) {
        if (size_t(end_ - p_) < n) fail(CAC_ERR_FORMAT, "checkpoint: unexpected end of data");
        if (n == 0) return;  // dst may be NULL for an empty array
        std::memcpy(dst, p_, n);
        p_ += n;
    }
    template <class T>
    T pod() {
        T v;
        raw(&v, sizeof v);
        return v;
    }
    uint64_t u64() { return pod<uint64_t>(); }
    std::string str(size_t max_len) {
        const uint64_t n = u64();
        if (n > max_len || n > size_t(end_ - p_))
            fail(CAC_ERR_FORMAT, "checkpoint: bad string length");
        std::string s(reinterpret_cast<const char *>(p_), size_t(n));
        p_ += n;
        return s;
    }
    // Reads a vector that must have exactly `expected` elements (its size is known from
    // the layout), into existing storage.
    template <class T, class Alloc>
    void vec_into(std::vector<T, Alloc> &v, size_t expected, const char *what) {
        const uint64_t n = u64();
        if (n != expected)
            fail(CAC_ERR_FORMAT, std::string("checkpoint: ") + what + " has the wrong size");
        v.resize(expected);
        raw(v.data(), expected * sizeof(T));
    }
    // Reads `count` elements into the first `count` of v (v is at least that long).
    template <class T, class Alloc>
    void prefix_into(std::vector<T, Alloc> &v, size_t count, const char *what) {
        const uint64_t n = u64();
        if (n != count || count > v.size())
            fail(CAC_ERR_FORMAT, std::string("checkpoint: ") + what + " has the wrong size");
        raw(v.data(), count * sizeof(T));
    }
    bool at_end() const { return p_ == end_; }
    size_t remaining() const { return size_t(end_ - p_); }

  private:
    const uint8_t *p_;
    const uint8_t *end_;
};

// A cac file: magic (8 bytes), format version (u32), kind (u32), payload size (u64),
// payload, CRC-32 of everything before it (u32).
void wrap_file(uint32_t kind, const std::vector<uint8_t> &payload, std::vector<uint8_t> &file);
// Checks magic, version, kind, size and checksum; returns the payload's span in `file`.
void unwrap_file(uint32_t kind, const std::vector<uint8_t> &file, const uint8_t **payload,
                 size_t *payload_size);
// The same for any kind: *kind and *version receive the file's (a version this library
// reads: kOldestFormatVersion .. kFormatVersion).
void unwrap_any_file(const std::vector<uint8_t> &file, uint32_t *kind, uint32_t *version,
                     const uint8_t **payload, size_t *payload_size);

// Writes a new temporary file beside `path` (created exclusively, never through a link),
// flushes it, renames it over `path` and flushes the folder: a crash never leaves a torn
// file, two writers leave one whole file, a reader never sees a partial one. Every error
// removes the temporary file.
void write_file_atomic(const std::string &path, const std::vector<uint8_t> &bytes);
// Reads a regular file (IO for a FIFO, a device or a folder) of at most kMaxFileBytes.
std::vector<uint8_t> read_file(const std::string &path);

// No cac file is larger: a 1M-transition buffer of 4000-dimensional observations is 32 GB.
constexpr uint64_t kMaxFileBytes = uint64_t(64) << 30;

constexpr uint32_t kFileKindAgent = 1;        // a checkpoint: everything training needs
constexpr uint32_t kFileKindCertificate = 2;  // cac_agent_export: what serving needs
// Version 2 added the calibration to checkpoints; version 1 files load without one.
// Version 3 added the stage-2 step check's reference policy and counters, version 4 the
// stage-2 gate's key and counters, version 5 the environment an agent last trained in (both
// kinds of file).
constexpr uint32_t kFormatVersion = 5;
constexpr uint32_t kOldestFormatVersion = 1;

}  // namespace cac

#endif
