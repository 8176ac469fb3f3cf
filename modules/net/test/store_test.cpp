#include "mapfuse/net/store.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "mapfuse/core/error.hpp"
#include "mapfuse/net/outbox.hpp"
#include "mapfuse/test/support.hpp"
#include "net_test_support.hpp"

namespace mapfuse::net {
namespace {

TEST(Store, PutIsIdempotentAndPersists) {
  test::TempDir dir;
  const auto chunks = splitUpload(testing::syntheticUpload(1, 4));
  {
    UploadStore store(dir.path());
    for (std::size_t i = 0; i < 3; ++i) {
      const auto r = store.put(chunks[i]);
      EXPECT_TRUE(r.stored);
      EXPECT_FALSE(r.duplicate);
    }
    EXPECT_TRUE(store.put(chunks[1]).duplicate);
    Chunk wrong_total = chunks[3];
    wrong_total.total = 9;
    EXPECT_THROW(store.put(wrong_total), InputError);
  }
  UploadStore reopened(dir.path());
  EXPECT_EQ(reopened.storedSeqs(1, chunks[0].upload_id), (std::vector<std::uint32_t>{0, 1, 2}));
  auto uploads = reopened.uploads();
  ASSERT_EQ(uploads.size(), 1u);
  EXPECT_FALSE(uploads[0].complete);
  EXPECT_EQ(uploads[0].keyframes, 2u);
  EXPECT_TRUE(reopened.latestCompleteUploads().empty());
  reopened.put(chunks[3]);
  reopened.put(chunks[4]);
  ASSERT_EQ(reopened.latestCompleteUploads().size(), 1u);
  const auto back = assembleUpload(reopened.chunks(1, chunks[0].upload_id));
  EXPECT_EQ(back.keyframes.size(), 4u);
  EXPECT_EQ(reopened.duplicateRows(), 0u);
}

TEST(Store, LatestCompleteUploadPerRobot) {
  test::TempDir dir;
  UploadStore store(dir.path());
  for (const auto& c : splitUpload(testing::syntheticUpload(2, 2))) store.put(c);
  const auto second = splitUpload(testing::syntheticUpload(2, 3));
  for (const auto& c : second) store.put(c);
  for (const auto& c : splitUpload(testing::syntheticUpload(1, 2))) store.put(c);
  const auto latest = store.latestCompleteUploads();
  ASSERT_EQ(latest.size(), 2u);
  EXPECT_EQ(latest[0].robot, 1);
  EXPECT_EQ(latest[1].upload_id, second[0].upload_id);
}

// kill -9 of the server: a child process stores chunks and reports each put() that returned
// (what the server would have acknowledged), then SIGKILLs itself with the database open.
// Every reported chunk must be in the store afterwards, and the store must open cleanly.
TEST(Store, AcknowledgedChunksSurviveSigkill) {
  test::TempDir dir;
  const auto chunks = splitUpload(testing::syntheticUpload(3, 12, 50000));
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const pid_t child = ::fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    ::close(fds[0]);
    UploadStore store(dir.path());
    for (std::size_t i = 0; i < 8; ++i) {
      store.put(chunks[i]);
      const std::uint32_t seq = chunks[i].seq;
      if (::write(fds[1], &seq, sizeof(seq)) != sizeof(seq)) ::_exit(2);
    }
    ::raise(SIGKILL);
    ::_exit(3);
  }
  ::close(fds[1]);
  std::vector<std::uint32_t> acked;
  std::uint32_t seq = 0;
  while (::read(fds[0], &seq, sizeof(seq)) == sizeof(seq)) acked.push_back(seq);
  ::close(fds[0]);
  int status = 0;
  ::waitpid(child, &status, 0);
  ASSERT_TRUE(WIFSIGNALED(status));
  EXPECT_EQ(WTERMSIG(status), SIGKILL);
  ASSERT_EQ(acked.size(), 8u);

  UploadStore store(dir.path());
  EXPECT_EQ(store.storedSeqs(3, chunks[0].upload_id), acked);
  for (const auto& c : chunks) store.put(c);  // the robot resends everything: no duplicates
  EXPECT_EQ(store.duplicateRows(), 0u);
  EXPECT_EQ(store.uploads().size(), 1u);
  EXPECT_EQ(store.uploads()[0].chunks, chunks.size());
}

TEST(Outbox, KeepsUploadsUntilSent) {
  test::TempDir dir;
  const auto chunks = splitUpload(testing::syntheticUpload(2, 3));
  {
    Outbox box(dir.path());
    box.save(chunks);
    box.save(chunks);  // idempotent
  }
  Outbox box(dir.path());
  const auto pending = box.pending();
  ASSERT_EQ(pending.size(), 1u);
  ASSERT_EQ(pending[0].size(), chunks.size());
  EXPECT_EQ(pending[0][2].payload, chunks[2].payload);
  EXPECT_EQ(pending[0][2].upload_id, chunks[2].upload_id);
  box.markSent(chunks[0].upload_id);
  EXPECT_TRUE(box.pending().empty());
}

}  // namespace
}  // namespace mapfuse::net
