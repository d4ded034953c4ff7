// SPDX-License-Identifier: Apache-2.0
// The pipeline that decodes and stores epochs off the capture loop: capture
// order in the store whatever order decoding finishes in, the in-flight bound,
// faults of the decoder, and finishing what is in flight.

#include "engine/epoch_pipeline.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <atomic>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>

#include "calib/epoch/epoch.h"
#include "tests/engine/gate.h"
#include "tests/testing/test_directory.h"
#include "util/atomic_file.h"

namespace rigcal::engine {
namespace {

namespace fs = std::filesystem;
using json = nlohmann::json;

constexpr uint32_t kWidth = 32, kHeight = 24;
constexpr int kCameras = 3;

// Epoch `n` of a rig of kCameras GREY cameras: frame sequence n, a period of
// 33 ms between epochs.
capture::GrabbedEpoch MakeEpoch(uint32_t n) {
  capture::GrabbedEpoch epoch;
  epoch.index = n;
  epoch.trigger_ns = 1'000'000'000 + int64_t{n} * 33'333'333;
  epoch.reference_ns = epoch.trigger_ns + 16'000'000;
  for (int c = 0; c < kCameras; ++c) {
    capture::EpochFrame frame;
    frame.camera = c;
    frame.sequence = n;
    frame.timestamp_ns = epoch.reference_ns + c * 1'000'000;
    frame.format = {capture::MakeFourCc('G', 'R', 'E', 'Y'), kWidth, kHeight, kWidth,
                    kWidth * kHeight};
    frame.data.assign(size_t{kWidth} * kHeight, static_cast<uint8_t>(40 * c + n));
    epoch.frames.push_back(std::move(frame));
  }
  return epoch;
}

EpochContext Context() {
  EpochContext context;
  context.trigger = "test";
  context.field = std::make_shared<const Field>();
  for (int c = 0; c < kCameras; ++c) context.device_ids.push_back("dev" + std::to_string(c));
  context.pixel_size_mm = 0.003;
  return context;
}

// Luma straight from the GREY bytes; no markers. What the test decoders wrap.
Expected<DecodedFrame> PlainLuma(const capture::EpochFrame& frame) {
  DecodedFrame out;
  out.luma.width = frame.format.width;
  out.luma.height = frame.format.height;
  out.luma.pixels = frame.data;
  return out;
}

class EpochPipelineTest : public ::testing::Test {
 protected:
  testing::TestDirectory tmp_{"pipeline"};
  const fs::path root_ = tmp_.path();
  void SetUp() override {
    auto store = EpochStore::Create(root_, "s1");
    ASSERT_TRUE(store.ok()) << store.error();
    store_ = std::move(*store);
  }
  std::unique_ptr<EpochPipeline> MakePipeline(FrameDecoder decoder, int max_in_flight = 2) {
    EpochPipelineOptions options;
    options.threads = 2;
    options.max_in_flight = max_in_flight;
    options.decoder = std::move(decoder);
    return std::make_unique<EpochPipeline>(store_.get(), options, [this](const EpochOutcome& o) {
      std::lock_guard lock(mutex_);
      finished_.push_back(o.sequence);
    });
  }

  json EpochJson(const std::string& id) {
    const auto text = ReadFile(store_->session_dir() / id / "epoch.json");
    EXPECT_TRUE(text.ok());
    return text.ok() ? json::parse(*text) : json();
  }

  std::unique_ptr<EpochStore> store_;
  std::mutex mutex_;
  std::vector<uint64_t> finished_;  // sequences, in the order on_finished saw them
};

TEST_F(EpochPipelineTest, ALaterEpochDecodedFirstIsStoredAfterTheEarlierOne) {
  // Camera 0 of epoch 0 is held; everything else decodes at once.
  Gate gate;
  std::atomic<int> passed{0};
  auto pipeline = MakePipeline([&](const capture::EpochFrame& frame, const Field&) {
    if (frame.sequence == 0 && frame.camera == 0 && !gate.Wait()) {
      return Expected<DecodedFrame>(MakeError("deadlock guard"));
    }
    auto out = PlainLuma(frame);
    ++passed;
    return out;
  });
  auto first = pipeline->Submit(MakeEpoch(0), Context());
  auto second = pipeline->Submit(MakeEpoch(1), Context());
  ASSERT_TRUE(first.ok()) << first.error();
  ASSERT_TRUE(second.ok()) << second.error();
  ASSERT_TRUE(gate.WaitForWaiters(1));
  // Every frame but the held one is decoded: epoch 1 is complete, epoch 0 not.
  for (int i = 0; i < 60000 && passed < 2 * kCameras - 1; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ASSERT_EQ(passed, 2 * kCameras - 1);
  EXPECT_EQ(second->outcome.wait_for(std::chrono::milliseconds(50)), std::future_status::timeout)
      << "epoch 1 was finished before epoch 0";
  EXPECT_EQ(store_->stored(), 0);
  EXPECT_EQ(pipeline->in_flight(), 2);

  gate.Open();
  const EpochOutcome& a = first->outcome.get();
  const EpochOutcome& b = second->outcome.get();
  EXPECT_EQ(a.id, "e0000") << a.error;
  EXPECT_EQ(b.id, "e0001") << b.error;
  EXPECT_EQ(a.cameras_stored, kCameras);
  EXPECT_EQ(finished_, (std::vector<uint64_t>{0, 1}));
  // Frame sequence numbers grow from one stored epoch to the next.
  const json e0 = EpochJson("e0000"), e1 = EpochJson("e0001");
  ASSERT_EQ(e0["cameras"].size(), size_t{kCameras});
  for (int c = 0; c < kCameras; ++c) {
    EXPECT_EQ(e0["cameras"][c]["sequence"], 0);
    EXPECT_EQ(e1["cameras"][c]["sequence"], 1);
    EXPECT_EQ(e0["cameras"][c]["device"], "dev" + std::to_string(c));
  }
  EXPECT_LT(e0["trigger_ns"].get<int64_t>(), e1["trigger_ns"].get<int64_t>());
  // Raw frames are stored as lossless PGM, and the reader of docs/formats.md takes them.
  const auto session = ReadSession(store_->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  ASSERT_EQ(session->epochs.size(), 2u);
  const auto image = LoadEpochImage(session->epochs[1].images[2]);
  ASSERT_TRUE(image.ok()) << image.error();
  EXPECT_EQ(image->at<uint8_t>(0, 0), 40 * 2 + 1);
}

TEST_F(EpochPipelineTest, BeyondTheBoundAnEpochIsRefusedAndTheHeldOnesAreAllStored) {
  Gate gate;
  auto pipeline = MakePipeline(
      [&](const capture::EpochFrame& frame, const Field&) {
        if (!gate.Wait()) return Expected<DecodedFrame>(MakeError("deadlock guard"));
        return PlainLuma(frame);
      },
      /*max_in_flight=*/2);
  ASSERT_TRUE(pipeline->Submit(MakeEpoch(0), Context()).ok());
  ASSERT_TRUE(pipeline->Submit(MakeEpoch(1), Context()).ok());
  EXPECT_TRUE(pipeline->full());
  const auto refused = pipeline->Submit(MakeEpoch(2), Context());
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error_code(), EBUSY);
  EXPECT_EQ(refused.error(), "2 epochs are still being decoded (max_pending_epochs 2)");
  EXPECT_EQ(pipeline->submitted(), 2u);

  gate.Open();
  pipeline->Drain();
  EXPECT_EQ(pipeline->in_flight(), 0);
  EXPECT_EQ(store_->stored(), 2);
  // Room again: the next one is taken and gets the next id.
  auto next = pipeline->Submit(MakeEpoch(3), Context());
  ASSERT_TRUE(next.ok()) << next.error();
  EXPECT_EQ(next->outcome.get().id, "e0002");
  const json e2 = EpochJson("e0002");
  EXPECT_EQ(e2["cameras"][0]["sequence"], 3);
}

TEST_F(EpochPipelineTest, ADecoderThatThrowsLeavesThatFrameOutAndNothingEscapes) {
  auto pipeline = MakePipeline([](const capture::EpochFrame& frame, const Field&) {
    if (frame.camera == 1) throw std::runtime_error("bad luck");
    if (frame.sequence == 1) throw 42;  // not even a std::exception
    return PlainLuma(frame);
  });
  auto partly = pipeline->Submit(MakeEpoch(0), Context());
  auto none = pipeline->Submit(MakeEpoch(1), Context());
  ASSERT_TRUE(partly.ok() && none.ok());
  const EpochOutcome& a = partly->outcome.get();
  ASSERT_TRUE(a.stored()) << a.error;
  EXPECT_EQ(a.cameras_stored, kCameras - 1);
  EXPECT_EQ(a.frames[1].error, "decoding failed: bad luck");
  const json e0 = EpochJson(a.id);
  ASSERT_EQ(e0["left_out"].size(), 1u);
  EXPECT_EQ(e0["left_out"][0]["index"], 1);
  EXPECT_EQ(e0["left_out"][0]["why"], "decoding failed: bad luck");

  const EpochOutcome& b = none->outcome.get();
  EXPECT_FALSE(b.stored());
  EXPECT_EQ(b.error, "epoch e0001: no camera delivered a usable frame");
  EXPECT_EQ(store_->stored(), 1);
  EXPECT_EQ(pipeline->in_flight(), 0);
}

TEST_F(EpochPipelineTest, AnEpochWithoutFramesIsRefused) {
  auto pipeline =
      MakePipeline([](const capture::EpochFrame& f, const Field&) { return PlainLuma(f); });
  const auto refused = pipeline->Submit(capture::GrabbedEpoch{}, Context());
  ASSERT_FALSE(refused.ok());
  EXPECT_EQ(refused.error_code(), EINVAL);
  EXPECT_EQ(pipeline->submitted(), 0u);
}

TEST_F(EpochPipelineTest, DestroyingItFinishesTheEpochsInFlight) {
  Gate gate;
  std::shared_future<EpochOutcome> outcome;
  {
    auto pipeline = MakePipeline([&](const capture::EpochFrame& frame, const Field&) {
      if (!gate.Wait()) return Expected<DecodedFrame>(MakeError("deadlock guard"));
      return PlainLuma(frame);
    });
    auto ticket = pipeline->Submit(MakeEpoch(0), Context());
    ASSERT_TRUE(ticket.ok());
    outcome = ticket->outcome;
    ASSERT_TRUE(gate.WaitForWaiters(1));
    std::thread opener([&] { gate.Open(); });
    pipeline.reset();  // blocks until the epoch is stored
    opener.join();
    EXPECT_EQ(store_->stored(), 1);
  }
  ASSERT_EQ(outcome.wait_for(std::chrono::seconds(0)), std::future_status::ready);
  EXPECT_EQ(outcome.get().id, "e0000");
  const auto session = ReadSession(store_->session_dir());
  ASSERT_TRUE(session.ok()) << session.error();
  EXPECT_EQ(session->epochs.size(), 1u);
}

}  // namespace
}  // namespace rigcal::engine
