#include "core/common/serialize.h"

#include <dirent.h>
#include <fcntl.h>
#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "core/common/rng.h"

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

namespace {

// The folder of path ("." for a bare name) and its last component.
void split_path(const std::string &path, std::string *dir, std::string *base) {
    const size_t slash = path.find_last_of('/');
    if (slash == std::string::npos) {
        *dir = ".";
        *base = path;
    } else {
        *dir = slash == 0 ? "/" : path.substr(0, slash);
        *base = path.substr(slash + 1);
    }
}

// A temporary file's name: the target's (cut to fit NAME_MAX), this host, this process and
// a random part: <base>.<host>.<pid>.<random>.tmp.
constexpr size_t kKeptBase = 200;

std::string host_tag() {
    char name[256] = "";
    ::gethostname(name, sizeof name - 1);
    uint32_t h = 2166136261u;  // FNV-1a: a short, stable tag of the host name
    for (const char *c = name; *c; ++c) h = (h ^ uint8_t(*c)) * 16777619u;
    char tag[16];
    std::snprintf(tag, sizeof tag, "%08x", h);
    return tag;
}

// Removes the temporaries that a killed save of the same target on this host left: those
// whose process no longer runs. Another host's (a shared folder) are never touched.
void remove_stale_temporaries(const std::string &dir, const std::string &base) {
    const std::string prefix = base.substr(0, kKeptBase) + "." + host_tag() + ".";
    DIR *d = ::opendir(dir.c_str());
    if (!d) return;
    while (const dirent *e = ::readdir(d)) {
        const std::string name = e->d_name;
        if (name.size() <= prefix.size() + 4 || name.compare(0, prefix.size(), prefix) != 0 ||
            name.compare(name.size() - 4, 4, ".tmp") != 0)
            continue;
        const long pid = std::strtol(name.c_str() + prefix.size(), nullptr, 10);
        if (pid > 0 && ::kill(pid_t(pid), 0) != 0 && errno == ESRCH)
            ::unlink((dir + "/" + name).c_str());
    }
    ::closedir(d);
}

// Creates a new temporary file beside path, never an existing one nor through a link
// (O_CREAT | O_EXCL fails on both), with a name unique to this call; the name stays within
// NAME_MAX however long the target's is.
int create_temporary(const std::string &dir, const std::string &base, std::string *tmp) {
    static std::atomic<uint64_t> counter{0};
    const std::string tag = host_tag();
    for (int attempt = 0; attempt < 100; ++attempt) {
        uint64_t x = uint64_t(getpid()) * 0x9E3779B97F4A7C15ULL ^ uint64_t(counter++) ^
                     uint64_t(std::chrono::steady_clock::now().time_since_epoch().count());
        const uint64_t id = splitmix64(x);
        char suffix[64];
        std::snprintf(suffix, sizeof suffix, ".%s.%ld.%08llx.tmp", tag.c_str(), long(getpid()),
                      (unsigned long long)(id & 0xFFFFFFFFULL));
        *tmp = dir + "/" + base.substr(0, kKeptBase) + suffix;
        const int fd =
            ::open(tmp->c_str(), O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0644);
        if (fd >= 0 || errno != EEXIST) return fd;
    }
    return -1;
}

}  // namespace

void write_file_atomic(const std::string &path, const std::vector<uint8_t> &bytes) {
    std::string dir, base, tmp;
    split_path(path, &dir, &base);
    if (base.empty()) fail(CAC_ERR_IO, "path: '" + path + "' names a folder, not a file");
    remove_stale_temporaries(dir, base);
    const int fd = create_temporary(dir, base, &tmp);
    if (fd < 0) fail(CAC_ERR_IO, "path: cannot create a file in '" + dir + "': " + errno_text());
    // Every way out after this point removes the temporary file.
    const auto give_up = [&](const std::string &what) {
        const std::string why = errno_text();
        ::close(fd);
        ::unlink(tmp.c_str());
        fail(CAC_ERR_IO, "path: cannot " + what + " '" + path + "': " + why);
    };
    size_t done = 0;
    while (done < bytes.size()) {
        const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
        if (n < 0 && errno == EINTR) continue;
        if (n <= 0) give_up("write");
        done += size_t(n);
    }
    if (::fsync(fd) != 0) give_up("flush");
    if (::close(fd) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        fail(CAC_ERR_IO, "path: cannot flush '" + path + "': " + why);
    }
    if (std::rename(tmp.c_str(), path.c_str()) != 0) {
        const std::string why = errno_text();
        ::unlink(tmp.c_str());
        fail(CAC_ERR_IO, "path: cannot rename onto '" + path + "': " + why);
    }
    // The rename is durable once the folder's entry is.
    const int dfd = ::open(dir.c_str(), O_RDONLY | O_DIRECTORY | O_CLOEXEC);
    if (dfd >= 0) {
        ::fsync(dfd);
        ::close(dfd);
    }
}

std::vector<uint8_t> read_file(const std::string &path) {
    // O_NONBLOCK: opening a FIFO must not wait for a writer; only regular files are read.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
    if (fd < 0) fail(CAC_ERR_IO, "path: cannot open '" + path + "': " + errno_text());
    struct stat st;
    if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
        ::close(fd);
        fail(CAC_ERR_IO, "path: '" + path + "' is not a regular file");
    }
    if (uint64_t(st.st_size) > kMaxFileBytes) {
        ::close(fd);
        fail(CAC_ERR_FORMAT, "path: '" + path + "' is larger than any cac file (" +
                                 std::to_string(kMaxFileBytes) + " bytes)");
    }
    std::vector<uint8_t> bytes;
    bytes.reserve(size_t(st.st_size));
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
        if (bytes.size() + size_t(n) > kMaxFileBytes) {
            ::close(fd);
            fail(CAC_ERR_FORMAT, "path: '" + path + "' grew past the largest cac file");
        }
        bytes.insert(bytes.end(), buf, buf + n);
    }
    ::close(fd);
    return bytes;
}

}  // namespace cac
