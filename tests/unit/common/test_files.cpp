// Files on disk: saves that race leave one whole file and no temporary, a reader never sees
// a partial one, a planted link is replaced rather than written through, long names save,
// and what is not a regular file is refused at once.
#include <dirent.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "core/common/error.h"
#include "core/common/serialize.h"
#include "core/rl/agent.h"

namespace cac {
namespace {

// A folder of the test's own under the test temporary directory, removed with what it holds
// when the test ends, so that runs leave nothing behind.
class ScratchDir {
  public:
    explicit ScratchDir(const char *name)
        : path_(testing::TempDir() + "cac_test_files_" + name + "_" + std::to_string(getpid())) {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
        EXPECT_TRUE(std::filesystem::create_directory(path_, ec)) << path_ << ": " << ec.message();
    }
    ScratchDir(const ScratchDir &) = delete;
    ScratchDir &operator=(const ScratchDir &) = delete;
    ~ScratchDir() {
        std::error_code ec;
        std::filesystem::remove_all(path_, ec);
    }
    const std::string &path() const { return path_; }

  private:
    std::string path_;
};

std::vector<std::string> entries(const std::string &dir) {
    std::vector<std::string> out;
    if (DIR *d = ::opendir(dir.c_str())) {
        while (dirent *e = ::readdir(d))
            if (std::string(e->d_name) != "." && std::string(e->d_name) != "..")
                out.push_back(e->d_name);
        ::closedir(d);
    }
    return out;
}

std::vector<uint8_t> file_of(uint8_t fill, size_t n) {
    std::vector<uint8_t> payload(n, fill), file;
    wrap_file(kFileKindAgent, payload, file);
    return file;
}

TEST(Files, TwoWritersLeaveOneWholeFileAndReadersNeverSeeAPartialOne) {
    const ScratchDir scratch("race");
    const std::string &dir = scratch.path();
    const std::string path = dir + "/agent.cac";
    const std::vector<uint8_t> a = file_of(0xAA, 300000), b = file_of(0x55, 200000);
    write_file_atomic(path, a);
    std::atomic<bool> stop{false};
    std::atomic<int> bad_reads{0}, reads{0}, failed_saves{0};
    std::thread reader([&] {
        while (!stop.load()) {
            const std::vector<uint8_t> got = read_file(path);
            const uint8_t *p;
            size_t n;
            try {
                unwrap_file(kFileKindAgent, got, &p, &n);
                if (got != a && got != b) ++bad_reads;
            } catch (const Error &) {
                ++bad_reads;
            }
            ++reads;
        }
    });
    const auto writer = [&](const std::vector<uint8_t> &bytes) {
        for (int i = 0; i < 200; ++i) try {
                write_file_atomic(path, bytes);
            } catch (const Error &) {
                ++failed_saves;
            }
    };
    std::thread w1(writer, std::cref(a)), w2(writer, std::cref(b));
    w1.join();
    w2.join();
    stop.store(true);
    reader.join();
    EXPECT_EQ(failed_saves.load(), 0);
    EXPECT_EQ(bad_reads.load(), 0) << "of " << reads.load() << " reads";
    EXPECT_GT(reads.load(), 10);
    EXPECT_EQ(entries(dir), std::vector<std::string>{"agent.cac"}) << "temporary files left";
}

// A process killed in the middle of saves leaves its temporary file; the next save to the
// same target removes it, and the target is always a whole file.
TEST(Files, SavesKilledMidwayLeaveNoTemporaryAfterTheNextSave) {
    const ScratchDir scratch("kill");
    const std::string &dir = scratch.path();
    const std::string path = dir + "/agent.cac";
    const std::vector<uint8_t> big = file_of(0x3C, 8 << 20);
    write_file_atomic(path, big);
    int killed = 0;
    for (int round = 0; round < 40; ++round) {
        const pid_t child = fork();
        if (child == 0) {
            // The child never returns into the test (it would run the rest of the suite).
            try {
                for (;;) write_file_atomic(path, big);
            } catch (...) {
                ::_exit(1);
            }
        }
        ::usleep(useconds_t(2000 + 1500 * (round % 7)));
        ::kill(child, SIGKILL);
        int status;
        ::waitpid(child, &status, 0);
        killed += WIFSIGNALED(status);
        const std::vector<uint8_t> got = read_file(path);
        ASSERT_EQ(got, big) << "round " << round << ": the target is not the whole file";
    }
    EXPECT_EQ(killed, 40);
    write_file_atomic(path, big);
    EXPECT_EQ(entries(dir), std::vector<std::string>{"agent.cac"}) << "temporary files left";
}

TEST(Files, APlantedLinkIsReplacedNotWrittenThrough) {
    const ScratchDir scratch("link");
    const std::string &dir = scratch.path();
    const std::string victim = dir + "/victim", path = dir + "/a.cac";
    {
        FILE *f = std::fopen(victim.c_str(), "w");
        ASSERT_NE(f, nullptr);
        std::fputs("precious", f);
        std::fclose(f);
    }
    ASSERT_EQ(::symlink(victim.c_str(), path.c_str()), 0);
    write_file_atomic(path, file_of(1, 100));
    EXPECT_EQ(read_file(victim), std::vector<uint8_t>({'p', 'r', 'e', 'c', 'i', 'o', 'u', 's'}));
    struct stat st;
    ASSERT_EQ(::lstat(path.c_str(), &st), 0);
    EXPECT_TRUE(S_ISREG(st.st_mode)) << "the path is a regular file now";
}

TEST(Files, LongNamesSave) {
    const ScratchDir scratch("long");
    const std::string &dir = scratch.path();
    const std::string path = dir + "/" + std::string(250, 'n');
    write_file_atomic(path, file_of(2, 10));
    EXPECT_EQ(read_file(path), file_of(2, 10));
    EXPECT_EQ(entries(dir).size(), 1u);
}

TEST(Files, WhatIsNotARegularFileIsRefusedAtOnce) {
    const ScratchDir scratch("fifo");
    const std::string &dir = scratch.path();
    const std::string fifo = dir + "/fifo";
    ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
    for (const std::string &p : {fifo, std::string("/dev/zero"), dir}) {
        const auto t0 = std::chrono::steady_clock::now();
        try {
            read_file(p);
            ADD_FAILURE() << p << " was read";
        } catch (const Error &e) {
            EXPECT_EQ(e.code(), CAC_ERR_IO) << p;
            EXPECT_NE(std::string(e.what()).find("not a regular file"), std::string::npos)
                << e.what();
        }
        EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1)) << p;
    }
    try {
        write_file_atomic(dir + "/", file_of(3, 10));
        ADD_FAILURE() << "a folder path was written";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_IO);
    }
    EXPECT_EQ(entries(dir), std::vector<std::string>{"fifo"});
}

// The options text round-trips: what creation accepts, a file holds and loading reads.
TEST(Files, OptionsBeyondWhatAFileHoldsAreRefusedAtCreationAndNulOnLoad) {
    std::string scale = "obs_scale=";
    for (int i = 0; i < 4000; ++i) scale += (i ? ",1.0000000000123456" : "1.0000000000123456");
    try {
        parse_agent_config(scale.c_str(), 4000, 1);
        ADD_FAILURE() << "a " << scale.size() << "-byte options text was accepted";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_INVALID_ARG);
        EXPECT_NE(std::string(e.what()).find("options"), std::string::npos);
    }
    Agent a(3, 1, parse_agent_config("actor_hidden=4;critic_hidden=4;buffer=10;batch=2", 3, 1), 1);
    std::vector<uint8_t> file;
    a.save(file);
    const uint8_t *p;
    size_t n;
    unwrap_file(kFileKindAgent, file, &p, &n);
    std::vector<uint8_t> payload(p, p + n);
    payload[24 + 3] = 0;  // inside the options text, which follows two u64 and its length
    try {
        Agent::load(payload.data(), payload.size(), 2);
        ADD_FAILURE() << "options with a NUL loaded";
    } catch (const Error &e) {
        EXPECT_EQ(e.code(), CAC_ERR_FORMAT);
        EXPECT_NE(std::string(e.what()).find("NUL"), std::string::npos) << e.what();
    }
}

}  // namespace
}  // namespace cac
