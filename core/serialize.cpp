#include "core/serialize.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>

namespace cac {
namespace {

const char kMagic[8] = {'C', 'A', 'C', 'F', 'I', 'L', 'E', '\x1a'};

struct Crc32Table {
    uint32_t t[256];
    Crc32Table() {
        for (uint32_t i = 0; i < 256; ++i) {
            uint32_t c = i;
            for (int k = 0; k < 8; ++k) c = (c & 1) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
            t[i] = c;
        }
    }
};

std::string errno_text() {
    return std::string(std::strerror(errno));
}

}  // namespace

uint32_t crc32(const uint8_t *data, size_t size) {
    static const Crc32Table table;
    uint32_t c = 0xFFFFFFFFu;
    for (size_t i = 0; i < size; ++i) c = table.t[(c ^ data[i]) & 0xFF] ^ (c >> 8);
    return c ^ 0xFFFFFFFFu;
}

void wrap_file(uint32_t kind, const std::vector<uint8_t> &payload, std::vector<uint8_t> &file) {
    file.clear();
    ByteWriter w(file);
    w.raw(kMagic, sizeof kMagic);
    w.pod(kFormatVersion);
    w.pod(kind);
    w.u64(payload.size());
    w.raw(payload.data(), payload.size());
    w.pod(crc32(file.data(), file.size()));
}

void unwrap_any_file(const std::vector<uint8_t> &file, uint32_t *kind, uint32_t *version,
                     const uint8_t **payload, size_t *payload_size) {
    const size_t header = sizeof kMagic + 4 + 4 + 8;
    if (file.size() < header + 4 || std::memcmp(file.data(), kMagic, sizeof kMagic) != 0)
        fail(CAC_ERR_FORMAT, "path: not a cac file (bad magic or too short)");
    ByteReader r(file.data() + sizeof kMagic, header - sizeof kMagic);
    const uint32_t file_version = r.pod<uint32_t>();
    const uint32_t file_kind = r.pod<uint32_t>();
    const uint64_t size = r.u64();
    if (file_version < kOldestFormatVersion || file_version > kFormatVersion)
        fail(CAC_ERR_FORMAT, "path: cac file format version " + std::to_string(file_version) +
                                 " is not supported (this library reads " +
                                 std::to_string(kOldestFormatVersion) + " to " +
                                 std::to_string(kFormatVersion) + ")");
    if (size != file.size() - header - 4)
        fail(CAC_ERR_FORMAT, "path: cac file is truncated or has trailing data");
    uint32_t stored;
    std::memcpy(&stored, file.data() + file.size() - 4, 4);
    if (stored != crc32(file.data(), file.size() - 4))
        fail(CAC_ERR_FORMAT, "path: cac file checksum mismatch (corrupted)");
    *kind = file_kind;
    *version = file_version;
    *payload = file.data() + header;
    *payload_size = size_t(size);
}

void unwrap_file(uint32_t kind, const std::vector<uint8_t> &file, const uint8_t **payload,
                 size_t *payload_size) {
    uint32_t file_kind, version;
    unwrap_any_file(file, &file_kind, &version, payload, payload_size);
    if (file_kind != kind) fail(CAC_ERR_FORMAT, "path: the cac file holds another kind of object");
}

void write_file_atomic(const std::string &path, const std::vector<uint8_t> &bytes) {
    const std::string tmp = path + ".tmp." + std::to_string(long(getpid()));
    const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd < 0) fail(CAC_ERR_IO, "path: cannot create '" + tmp + "': " + errno_text());
    size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) {
            const std::string why = errno_text();
            ::close(fd);
            ::unlink(tmp.c_str());
            fail(CAC_ERR_IO, "path: cannot write '" + tmp + "': " + why);
        }
        done += size_t(n);
    }
    if (::fsync(fd) != 0 || ::close(fd) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        fail(CAC_ERR_IO, "path: cannot flush '" + tmp + "': " + why);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        fail(CAC_ERR_IO, "path: cannot rename onto '" + path + "': " + why);
    }
}

std::vector<uint8_t> read_file(const std::string &path) {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0) fail(CAC_ERR_IO, "path: cannot open '" + path + "': " + errno_text());
    std::vector<uint8_t> bytes;
    uint8_t buf[1 << 16];
    for (;;) {
        const ssize_t n = ::read(fd, buf, sizeof buf);
        if (n < 0 && errno == EINTR) continue;
        if (n < 0) {
            const std::string why = errno_text();
            ::close(fd);
            fail(CAC_ERR_IO, "path: cannot read '" + path + "': " + why);
        }
        if (n == 0) break;
        bytes.insert(bytes.end(), buf, buf + n);
    }
    ::close(fd);
    return bytes;
}

}  // namespace cac
