// Reads with a size cap and the safe writes: special files written in place, symbolic links
// followed, write errors reported, folders replaced as a unit, stale temporaries removed.

#include "core/file_io.h"
#include "test_support.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <sstream>
#include <thread>

#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

namespace decouple {
namespace {

namespace fs = std::filesystem;

std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// A process id that is certainly not running: a child that has exited and been reaped.
pid_t dead_pid() {
  const pid_t child = fork();
  if (child == 0) _exit(0);
  int status = 0;
  waitpid(child, &status, 0);
  return child;
}

TEST(FileIo, DiskFullIsReported) {
  const Status st = write_file_atomically("/dev/full", "some bytes");
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "/dev/full: error: cannot write (No space left on device)");
}

// The piecewise writer of long outputs reports a full disk once, at close, under the name shown.
TEST(FileIo, FileWriterReportsTheFirstWriteErrorAtClose) {
  Result<FileWriter> w = FileWriter::create("/dev/full", "out/mechanics.bvh");
  ASSERT_TRUE(w.ok()) << w.message();
  for (int i = 0; i < 3000; ++i) {  // past one block, so a write happens before close
    w.value().buffer() += std::string(1000, 'x');
    w.value().flush_if_full();
  }
  const Status st = w.value().close();
  ASSERT_FALSE(st.ok());
  EXPECT_EQ(st.message(), "out/mechanics.bvh: error: cannot write (No space left on device)");
  const std::string path = testing::temp_path("pieces.txt");
  Result<FileWriter> ok = FileWriter::create(path, path);
  ASSERT_TRUE(ok.ok()) << ok.message();
  ok.value().buffer() += "one\n";
  ok.value().flush_if_full();
  ok.value().buffer() += "two\n";
  ASSERT_TRUE(ok.value().close().ok());
  EXPECT_EQ(read_file(path).value(), "one\ntwo\n");
  Result<FileWriter> none = FileWriter::create(testing::temp_path("no/such/folder/f"), "f");
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.message().find("f: error: cannot create"), std::string::npos) << none.message();
}

TEST(FileIo, DeviceNodesAreWrittenInPlaceNotReplaced) {
  ASSERT_TRUE(write_file_atomically("/dev/null", "discarded").ok());
  struct stat st {};
  ASSERT_EQ(stat("/dev/null", &st), 0);
  EXPECT_TRUE(S_ISCHR(st.st_mode)) << "/dev/null must still be the character device";
}

TEST(FileIo, APipeIsWrittenInPlace) {
  const std::string fifo = testing::temp_path("pipe");
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  std::string received;
  std::thread reader([&] { received = slurp(fifo); });
  const Status st = write_file_atomically(fifo, "through the pipe");
  reader.join();
  ASSERT_TRUE(st.ok()) << st.message();
  EXPECT_EQ(received, "through the pipe");
  struct stat info {};
  ASSERT_EQ(stat(fifo.c_str(), &info), 0);
  EXPECT_TRUE(S_ISFIFO(info.st_mode));
}

TEST(FileIo, SymbolicLinksAreFollowedAndKept) {
  const std::string dir = testing::temp_path("links");
  fs::create_directories(dir);
  const std::string target = dir + "/target.txt", link = dir + "/link.txt", dangling = dir + "/dangling.txt";
  ASSERT_TRUE(write_file_atomically(target, "old").ok());
  fs::create_symlink("target.txt", link);
  ASSERT_TRUE(write_file_atomically(link, "new").ok());
  EXPECT_TRUE(fs::is_symlink(link));
  EXPECT_EQ(slurp(target), "new");
  // A dangling link's target is created.
  fs::create_symlink("made.txt", dangling);
  ASSERT_TRUE(write_file_atomically(dangling, "made").ok());
  EXPECT_TRUE(fs::is_symlink(dangling));
  EXPECT_EQ(slurp(dir + "/made.txt"), "made");
}

TEST(FileIo, AReplacedFileKeepsItsPermissions) {
  const std::string path = testing::temp_path("private.txt");
  ASSERT_TRUE(write_file_atomically(path, "one").ok());
  fs::permissions(path, fs::perms::owner_read | fs::perms::owner_write);
  ASSERT_TRUE(write_file_atomically(path, "two").ok());
  EXPECT_EQ(fs::status(path).permissions() & fs::perms::all, fs::perms::owner_read | fs::perms::owner_write);
  EXPECT_EQ(slurp(path), "two");
}

TEST(FileIo, ReadRefusesFoldersAndOversizedInputBeforeReading) {
  const std::string dir = testing::temp_path("a_folder");
  fs::create_directories(dir);
  Result<std::string> folder = read_file(dir);
  ASSERT_FALSE(folder.ok());
  EXPECT_EQ(folder.message(), dir + ": error: is a folder, not a file");

  const std::string big = testing::temp_path("big.bin");
  ASSERT_TRUE(write_file_atomically(big, std::string(5000, 'x')).ok());
  Result<std::string> refused = read_file(big, 4096);
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.message(), big + ": error: file is 5000 bytes, larger than the 4096 bytes this input may be");
  EXPECT_TRUE(read_file(big, 5000).ok());

  // A device that never ends is cut at the cap instead of exhausting memory.
  Result<std::string> zero = read_file("/dev/zero", 1 << 20);
  ASSERT_FALSE(zero.ok());
  EXPECT_NE(zero.message().find("more than 1 MiB to read"), std::string::npos) << zero.message();
}

TEST(FileIo, StaleTemporariesOfDeadProcessesAreRemoved) {
  const std::string dir = testing::temp_path("stale");
  fs::create_directories(dir);
  const std::string dead = dir + "/clip.bvh.decouple-tmp." + std::to_string(dead_pid());
  const std::string live = dir + "/clip.bvh.decouple-tmp." + std::to_string(getppid());  // our parent is running
  const std::string mine = dir + "/notes.tmp.12345";                                     // not ours: kept
  // Made without the writer: it cleans a folder once per process, at its first write there.
  for (const std::string& p : {dead, live, mine}) std::ofstream(p) << "x";
  fs::create_directories(dir + "/split.decouple-tmp." + std::to_string(dead_pid()) + "/inside");
  ASSERT_TRUE(write_file_atomically(dir + "/clip.bvh", "new").ok());  // the first write cleans its folder
  EXPECT_FALSE(fs::exists(dead));
  EXPECT_TRUE(fs::exists(live));
  EXPECT_TRUE(fs::exists(mine));
  int left = 0;
  for (const auto& e : fs::directory_iterator(dir)) left += e.path().filename().string().rfind("split.", 0) == 0 ? 1 : 0;
  EXPECT_EQ(left, 0) << "a dead process's staging folder is removed too";
}

TEST(FileIo, StagedFolderReplacesTheSetAsAUnit) {
  const std::string out = testing::temp_path("split_out");
  const std::vector<std::string> own = {"a.txt", "b.txt"};
  {
    Result<StagedFolder> s = StagedFolder::begin(out, own);
    ASSERT_TRUE(s.ok()) << s.message();
    ASSERT_TRUE(write_file_atomically(s.value().path("a.txt"), "a1").ok());
    ASSERT_TRUE(write_file_atomically(s.value().path("b.txt"), "b1").ok());
    EXPECT_FALSE(fs::exists(out)) << "nothing is visible before commit";
    ASSERT_TRUE(s.value().commit().ok());
  }
  EXPECT_EQ(slurp(out + "/a.txt"), "a1");
  {
    // A run that fails half way (no commit) leaves the old set whole and no temporary behind.
    Result<StagedFolder> s = StagedFolder::begin(out, own);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE(write_file_atomically(s.value().path("a.txt"), "a2").ok());
  }
  EXPECT_EQ(slurp(out + "/a.txt"), "a1");
  EXPECT_EQ(slurp(out + "/b.txt"), "b1");
  for (const auto& e : fs::directory_iterator(fs::path(out).parent_path()))
    EXPECT_EQ(e.path().filename().string().find("split_out.decouple-tmp"), std::string::npos) << e.path();
  {
    Result<StagedFolder> s = StagedFolder::begin(out, own);
    ASSERT_TRUE(s.ok());
    ASSERT_TRUE(write_file_atomically(s.value().path("a.txt"), "a3").ok());
    ASSERT_TRUE(s.value().commit().ok());
  }
  EXPECT_EQ(slurp(out + "/a.txt"), "a3");
  EXPECT_FALSE(fs::exists(out + "/b.txt")) << "the folder is the new set, not a mix";
}

TEST(FileIo, StagedFolderRefusesAFolderWithTheUsersFiles) {
  const std::string out = testing::temp_path("users_folder");
  fs::create_directories(out);
  ASSERT_TRUE(write_file_atomically(out + "/thesis.tex", "keep me").ok());
  Result<StagedFolder> s = StagedFolder::begin(out, {"a.txt"});
  ASSERT_FALSE(s.ok());
  EXPECT_EQ(s.message(), out +
                             ": error: the folder holds 'thesis.tex', which this command did not write; give a new or empty folder "
                             "(it is replaced as a whole)");
  EXPECT_EQ(slurp(out + "/thesis.tex"), "keep me");
}

TEST(FileIo, BoundedLinesRefuseEndlessInput) {
  std::istringstream in("short\n" + std::string(100, 'x') + "\nlast");
  std::string line;
  bool too_long = false;
  ASSERT_TRUE(read_bounded_line(in, line, 50, too_long));
  EXPECT_EQ(line, "short");
  EXPECT_FALSE(read_bounded_line(in, line, 50, too_long));
  EXPECT_TRUE(too_long);
  std::istringstream tail("a\r\nb");
  ASSERT_TRUE(read_bounded_line(tail, line, 50, too_long));
  EXPECT_EQ(line, "a\r");  // CR is the parser's business, as with std::getline
  ASSERT_TRUE(read_bounded_line(tail, line, 50, too_long));
  EXPECT_EQ(line, "b");
  EXPECT_FALSE(read_bounded_line(tail, line, 50, too_long));
  EXPECT_FALSE(too_long);
}

}  // namespace
}  // namespace decouple
