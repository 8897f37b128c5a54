// Framing, CRC and the parser's behaviour on bad input (codec.h). Frames are built with
// EncodeFrame from raw payload bytes; messages_test.cc checks the bytes against golden frames.
#include "vigil/mavlink/codec.h"

#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <stdexcept>
#include <string_view>
#include <vector>

namespace vigil::mavlink {
namespace {

using Bytes = std::vector<std::uint8_t>;

constexpr std::uint32_t kAttitudeId = 30;   // 28-byte payload, no extensions
constexpr std::uint32_t kGpsRawIntId = 24;  // 30 bytes + 22 of extensions
constexpr std::uint32_t kOdometryId = 331;  // 233 bytes, the longest vigil knows

struct Collected {
  std::vector<RawFrame> frames;
  Parser::FrameFn Fn() {
    return [this](const RawFrame& f) { frames.push_back(f); };
  }
};

// Payload bytes below 0xF0: no start marker inside, so that a resynchronising parser finds
// none there.
Bytes Payload(std::size_t n, std::uint8_t first = 1) {
  Bytes p(n);
  for (std::size_t i = 0; i < n; ++i) p[i] = static_cast<std::uint8_t>((first + 7 * i) % 0xF0);
  return p;
}

Bytes Concat(std::initializer_list<Bytes> parts) {
  Bytes out;
  for (const Bytes& p : parts) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// The CRC written bit by bit (the codec works byte-wise): a second derivation of the same sum.
std::uint16_t BitwiseCrc(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF) {
  for (const std::uint8_t b : bytes) {
    crc ^= b;
    for (int k = 0; k < 8; ++k) crc = (crc & 1) ? (crc >> 1) ^ 0x8408 : crc >> 1;
  }
  return crc;
}

// Appends the checksum of frame[1..] and CRC_EXTRA of `msgid`.
void Seal(Bytes& frame, std::uint32_t msgid) {
  std::uint16_t crc = BitwiseCrc(std::span(frame).subspan(1));
  crc = BitwiseCrc(std::array{FindMessage(msgid)->crc_extra}, crc);
  frame.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  frame.push_back(static_cast<std::uint8_t>(crc >> 8));
}

bool SameFrames(const std::vector<RawFrame>& a, const std::vector<RawFrame>& b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    if (!(a[i].header == b[i].header) || a[i].msgid != b[i].msgid || a[i].payload != b[i].payload ||
        a[i].v1 != b[i].v1) {
      return false;
    }
  }
  return true;
}

TEST(MavlinkCrc, CheckValueOfMcrf4xx) {
  const std::string_view check = "123456789";
  const Bytes bytes(check.begin(), check.end());
  EXPECT_EQ(Crc16(bytes), 0x6F91);
  // Accumulated in two pieces gives the same sum.
  EXPECT_EQ(Crc16(std::span(bytes).subspan(4), Crc16(std::span(bytes).first(4))), 0x6F91);
  EXPECT_EQ(Crc16({}), 0xFFFF);
}

TEST(MavlinkCrc, ByteWiseStepEqualsBitWise) {
  std::mt19937 rng(20240611);
  for (int i = 0; i < 2000; ++i) {
    const auto crc = static_cast<std::uint16_t>(rng());
    const auto byte = static_cast<std::uint8_t>(rng());
    ASSERT_EQ(Crc16Accumulate(byte, crc), BitwiseCrc(std::array{byte}, crc));
  }
}

TEST(MavlinkKnownMessages, SortedByIdAndFindable) {
  const auto known = KnownMessages();
  ASSERT_EQ(known.size(), 18u);
  for (std::size_t i = 0; i < known.size(); ++i) {
    if (i > 0) {
      EXPECT_LT(known[i - 1].id, known[i].id);
    }
    EXPECT_EQ(FindMessage(known[i].id), &known[i]);
    EXPECT_LE(known[i].min_length, known[i].max_length);
  }
  EXPECT_EQ(FindMessage(1), nullptr);
  EXPECT_EQ(FindMessage(0xFFFFFF), nullptr);
}

TEST(MavlinkEncodeFrame, HeaderLayoutAndChecksum) {
  const Bytes payload = Payload(28);
  const Bytes frame = EncodeFrame({.seq = 7, .sysid = 42, .compid = 191}, kOdometryId, payload);
  ASSERT_EQ(frame.size(), 10u + 28u + 2u);
  EXPECT_EQ(frame[0], kMagicV2);
  EXPECT_EQ(frame[1], 28);  // length
  EXPECT_EQ(frame[2], 0);   // incompat_flags
  EXPECT_EQ(frame[3], 0);   // compat_flags
  EXPECT_EQ(frame[4], 7);
  EXPECT_EQ(frame[5], 42);
  EXPECT_EQ(frame[6], 191);
  EXPECT_EQ(frame[7], 331 & 0xFF);  // message id, 24 bits little-endian
  EXPECT_EQ(frame[8], 331 >> 8);
  EXPECT_EQ(frame[9], 0);
  EXPECT_TRUE(std::equal(payload.begin(), payload.end(), frame.begin() + 10));
  Bytes resealed(frame.begin(), frame.end() - 2);
  Seal(resealed, kOdometryId);
  EXPECT_EQ(resealed, frame);
}

TEST(MavlinkEncodeFrame, TruncatesTrailingZerosKeepingOneByte) {
  Bytes payload(52, 0);
  payload[0] = 5;
  payload[10] = 9;
  EXPECT_EQ(EncodeFrame({}, kGpsRawIntId, payload)[1], 11);
  EXPECT_EQ(EncodeFrame({}, kGpsRawIntId, Bytes(52, 0))[1], 1);
  const Bytes empty = EncodeFrame({}, kGpsRawIntId, {});
  ASSERT_EQ(empty.size(), 13u);
  EXPECT_EQ(empty[1], 1);
  EXPECT_EQ(empty[10], 0);
  // A zero inside the payload stays.
  payload[11] = 0;
  payload[12] = 3;
  EXPECT_EQ(EncodeFrame({}, kGpsRawIntId, payload)[1], 13);
}

TEST(MavlinkEncodeFrame, ThrowsForUnknownIdOrLongPayload) {
  EXPECT_THROW(EncodeFrame({}, 1, Payload(4)), std::invalid_argument);
  EXPECT_THROW(EncodeFrame({}, kAttitudeId, Payload(29)), std::invalid_argument);
  EXPECT_NO_THROW(EncodeFrame({}, kAttitudeId, Payload(28)));
}

TEST(MavlinkParser, FrameRoundTripPadsTruncatedPayload) {
  Bytes payload = Payload(30);  // GPS_RAW_INT without its extensions
  payload[29] = 0;              // and a trailing zero that the encoder drops
  Parser parser;
  Collected got;
  parser.Feed(EncodeFrame({3, 4, 5}, kGpsRawIntId, payload), got.Fn());
  ASSERT_EQ(got.frames.size(), 1u);
  const RawFrame& f = got.frames[0];
  EXPECT_EQ(f.msgid, kGpsRawIntId);
  EXPECT_EQ(f.header, (Header{3, 4, 5}));
  EXPECT_FALSE(f.v1);
  payload.resize(52, 0);
  EXPECT_EQ(f.payload, payload);
  EXPECT_EQ(parser.stats(), (ParserStats{.frames = 1}));
}

TEST(MavlinkParser, BadCrcCountedAndSkipped) {
  Bytes bad = EncodeFrame({}, kAttitudeId, Payload(28));
  bad[20] ^= 0x01;
  const Bytes good = EncodeFrame({.seq = 9}, kAttitudeId, Payload(28, 50));
  Parser parser;
  Collected got;
  parser.Feed(Concat({bad, good}), got.Fn());
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].header.seq, 9);
  EXPECT_EQ(parser.stats().bad_crc, 1u);
  // The bad frame's bytes are all discarded: its start marker and then the bytes hunted over.
  EXPECT_EQ(parser.stats().bytes_skipped, bad.size());
  EXPECT_EQ(parser.stats().frames, 1u);
}

TEST(MavlinkParser, ChecksumCoversCrcExtra) {
  // The same bytes sealed with another message's CRC_EXTRA do not pass.
  Bytes frame = EncodeFrame({}, kAttitudeId, Payload(28));
  frame.resize(frame.size() - 2);
  std::uint16_t crc = Crc16(std::span(frame).subspan(1));
  crc = Crc16Accumulate(FindMessage(kGpsRawIntId)->crc_extra, crc);
  frame.push_back(static_cast<std::uint8_t>(crc));
  frame.push_back(static_cast<std::uint8_t>(crc >> 8));
  Parser parser;
  Collected got;
  parser.Feed(frame, got.Fn());
  EXPECT_TRUE(got.frames.empty());
  EXPECT_EQ(parser.stats().bad_crc, 1u);
}

TEST(MavlinkParser, TruncatedFrameThenGoodFrames) {
  // A frame cut short by a lost link: its length runs into the next frames. Once its claimed
  // length has arrived its checksum fails, and the parser finds the next start marker inside
  // the bytes it holds: no good frame is lost, they come out once the cut one is decided.
  const Bytes cut = EncodeFrame({.seq = 1}, kOdometryId, Payload(200));  // claims 212 bytes
  Bytes stream(cut.begin(), cut.begin() + 60);
  for (std::uint8_t seq = 2; seq < 8; ++seq) {
    const Bytes good = EncodeFrame({.seq = seq}, kAttitudeId, Payload(28, seq));
    stream.insert(stream.end(), good.begin(), good.end());
  }
  for (const bool bytewise : {false, true}) {
    Parser parser;
    Collected got;
    if (bytewise) {
      for (const std::uint8_t b : stream) parser.Feed(std::span(&b, 1), got.Fn());
    } else {
      parser.Feed(stream, got.Fn());
    }
    ASSERT_EQ(got.frames.size(), 6u) << "bytewise " << bytewise;
    for (std::size_t i = 0; i < 6; ++i) EXPECT_EQ(got.frames[i].header.seq, i + 2);
    EXPECT_EQ(parser.stats().bad_crc, 1u);
    EXPECT_EQ(parser.stats().frames, 6u);
    EXPECT_EQ(parser.stats().bytes_skipped, 60u);
  }
}

TEST(MavlinkParser, GoodFrameStartingInsideACorruptedOne) {
  // A corrupted length byte makes the first frame swallow the whole second one; resynchronising
  // from the byte after the bad start marker still finds the second.
  Bytes first = EncodeFrame({.seq = 1}, kAttitudeId, Payload(28));
  first[1] = 27;  // the checksum now sits one byte early: bad
  const Bytes second = EncodeFrame({.seq = 2}, kAttitudeId, Payload(28, 90));
  Parser parser;
  Collected got;
  parser.Feed(Concat({first, second}), got.Fn());
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].header.seq, 2);
  EXPECT_EQ(parser.stats().bad_crc, 1u);
}

TEST(MavlinkParser, LengthAboveMaxCountedAsBadLength) {
  Bytes frame = {kMagicV2, 29, 0, 0, 0, 1, 1, kAttitudeId, 0, 0};
  const Bytes body = Payload(29);
  frame.insert(frame.end(), body.begin(), body.end());
  Seal(frame, kAttitudeId);
  const Bytes good = EncodeFrame({.seq = 5}, kAttitudeId, Payload(28));
  Parser parser;
  Collected got;
  parser.Feed(Concat({frame, good}), got.Fn());
  EXPECT_EQ(parser.stats().bad_length, 1u);
  EXPECT_EQ(parser.stats().bad_crc, 0u);  // refused on its header, before any checksum
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].header.seq, 5);
}

TEST(MavlinkParser, UnknownIdCountedAndSkippedWhole) {
  // Message id 1 (SYS_STATUS) is not one of vigil's; its payload holds a start marker that must
  // not be taken for a frame.
  Bytes unknown = {kMagicV2, 6, 0, 0, 0, 1, 1, 1, 0, 0, 0xFD, 0xFE, 3, 4, 5, 6, 0x12, 0x34};
  const Bytes good = EncodeFrame({.seq = 8}, kAttitudeId, Payload(28));
  Parser parser;
  Collected got;
  parser.Feed(Concat({unknown, good}), got.Fn());
  EXPECT_EQ(parser.stats().unknown_id, 1u);
  EXPECT_EQ(parser.stats().bytes_skipped, 0u);
  EXPECT_EQ(parser.stats().bad_crc, 0u);
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].header.seq, 8);
}

TEST(MavlinkParser, GarbageBetweenFramesCountedAsSkipped) {
  const Bytes a = EncodeFrame({.seq = 1}, kAttitudeId, Payload(28));
  const Bytes b = EncodeFrame({.seq = 2}, kGpsRawIntId, Payload(52));
  const Bytes garbage = {0x00, 0x55, 0xAA, 0x13, 0x37, 0xFC, 0xFF};
  Parser parser;
  Collected got;
  parser.Feed(Concat({garbage, a, garbage, garbage, b, garbage}), got.Fn());
  ASSERT_EQ(got.frames.size(), 2u);
  EXPECT_EQ(got.frames[0].header.seq, 1);
  EXPECT_EQ(got.frames[1].header.seq, 2);
  EXPECT_EQ(parser.stats().bytes_skipped, 4 * garbage.size());
  EXPECT_EQ(parser.stats().frames, 2u);
  EXPECT_EQ(parser.stats().bad_crc, 0u);
}

TEST(MavlinkParser, IncompatFlagsOtherThanSigningSkipFrame) {
  Bytes frame = EncodeFrame({.seq = 1}, kAttitudeId, Payload(28));
  frame[2] = 0x02;
  frame.resize(frame.size() - 2);
  Seal(frame, kAttitudeId);  // a correct checksum: the flag alone refuses it
  const Bytes good = EncodeFrame({.seq = 2}, kAttitudeId, Payload(28));
  Parser parser;
  Collected got;
  parser.Feed(Concat({frame, good}), got.Fn());
  EXPECT_EQ(parser.stats().bad_incompat, 1u);
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].header.seq, 2);
}

TEST(MavlinkParser, V1FrameOfKnownMessageAccepted) {
  Bytes frame = {kMagicV1, 28, 11, 12, 13, kAttitudeId};
  const Bytes body = Payload(28);
  frame.insert(frame.end(), body.begin(), body.end());
  Seal(frame, kAttitudeId);
  Parser parser;
  Collected got;
  parser.Feed(frame, got.Fn());
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_TRUE(got.frames[0].v1);
  EXPECT_EQ(got.frames[0].header, (Header{11, 12, 13}));
  EXPECT_EQ(got.frames[0].payload, body);
  EXPECT_EQ(parser.stats(), (ParserStats{.frames = 1, .v1_frames = 1}));
}

TEST(MavlinkParser, SignedFrameAcceptedSignatureSkipped) {
  Bytes frame = EncodeFrame({.seq = 4}, kAttitudeId, Payload(28));
  frame[2] = kIncompatSigned;
  frame.resize(frame.size() - 2);
  Seal(frame, kAttitudeId);
  // link id, 48-bit timestamp, 48-bit signature; start markers inside must not matter.
  const Bytes signature = {1, 0xFD, 0xFE, 3, 4, 5, 6, 7, 8, 9, 0xFD, 11, 12};
  const Bytes next = EncodeFrame({.seq = 5}, kAttitudeId, Payload(28));
  Parser parser;
  Collected got;
  parser.Feed(Concat({frame, signature, next}), got.Fn());
  ASSERT_EQ(got.frames.size(), 2u);
  EXPECT_EQ(got.frames[0].header.seq, 4);
  EXPECT_EQ(got.frames[0].payload, Payload(28));
  EXPECT_EQ(got.frames[1].header.seq, 5);
  EXPECT_EQ(parser.stats(), (ParserStats{.frames = 2, .signed_frames = 1}));
}

TEST(MavlinkParser, LongestFrameFitsTheBuffer) {
  // A signed frame of 255 payload bytes (an unknown id: no length limit) is 280 bytes.
  Bytes frame(kMaxFrameLength, 0x42);
  const std::array<std::uint8_t, 10> header = {kMagicV2, 255, kIncompatSigned, 0, 0, 1, 1, 0x99,
                                               0x99,     0x00};
  std::copy(header.begin(), header.end(), frame.begin());
  ASSERT_EQ(frame.size(), 280u);
  const Bytes good = EncodeFrame({.seq = 3}, kOdometryId, Payload(233));
  Parser parser;
  Collected got;
  parser.Feed(Concat({frame, good}), got.Fn());
  EXPECT_EQ(parser.stats().unknown_id, 1u);
  ASSERT_EQ(got.frames.size(), 1u);
  EXPECT_EQ(got.frames[0].payload.size(), 233u);
}

TEST(MavlinkParser, FrameSplitAtEveryPointAcrossTwoFeeds) {
  const Bytes frame = EncodeFrame({.seq = 6}, kGpsRawIntId, Payload(52));
  for (std::size_t cut = 0; cut <= frame.size(); ++cut) {
    Parser parser;
    Collected got;
    parser.Feed(std::span(frame).first(cut), got.Fn());
    EXPECT_EQ(got.frames.size(), cut == frame.size() ? 1u : 0u);
    parser.Feed(std::span(frame).subspan(cut), got.Fn());
    ASSERT_EQ(got.frames.size(), 1u) << "cut at " << cut;
    EXPECT_EQ(got.frames[0].header.seq, 6);
  }
}

// A stream of good, corrupted, cut and unknown frames and garbage, all from `rng`.
Bytes RandomStream(std::mt19937& rng) {
  const auto known = KnownMessages();
  Bytes out;
  const int pieces = std::uniform_int_distribution<int>(0, 8)(rng);
  for (int i = 0; i < pieces; ++i) {
    const int kind = std::uniform_int_distribution<int>(0, 5)(rng);
    const MessageInfo& m = known[rng() % known.size()];
    Bytes payload(rng() % (m.max_length + 1));
    for (auto& b : payload) b = static_cast<std::uint8_t>(rng() % 3 == 0 ? 0 : rng());
    Bytes piece = EncodeFrame({static_cast<std::uint8_t>(rng())}, m.id, payload);
    if (kind == 1) piece[rng() % piece.size()] ^= static_cast<std::uint8_t>(1 + rng() % 255);
    if (kind == 2) piece.resize(rng() % piece.size());
    if (kind == 3) piece[2] = static_cast<std::uint8_t>(rng());  // any incompat flags
    if (kind == 4) piece[7] = static_cast<std::uint8_t>(rng());  // often an unknown id
    if (kind == 5) {                                             // garbage, start markers likely
      piece.resize(rng() % 40);
      for (auto& b : piece)
        b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0xFD + rng() % 2 : rng());
    }
    out.insert(out.end(), piece.begin(), piece.end());
  }
  return out;
}

TEST(MavlinkParser, ByteAtATimeEqualsWholeBuffer) {
  std::mt19937 rng(7);
  for (int trial = 0; trial < 200; ++trial) {
    const Bytes stream = RandomStream(rng);
    Parser whole, single;
    Collected a, b;
    whole.Feed(stream, a.Fn());
    for (const std::uint8_t byte : stream) single.Feed(std::span(&byte, 1), b.Fn());
    ASSERT_TRUE(SameFrames(a.frames, b.frames)) << "trial " << trial;
    ASSERT_EQ(whole.stats(), single.stats()) << "trial " << trial;
  }
}

TEST(MavlinkParser, RandomBuffersNeverCrashAndStatsStayConsistent) {
  std::mt19937 rng(20260722);
  std::uint64_t total_frames = 0, total_bad = 0;
  for (int trial = 0; trial < 10000; ++trial) {
    Bytes stream;
    if (trial % 2 == 0) {
      stream = RandomStream(rng);
    } else {  // plain noise
      stream.resize(rng() % 600);
      for (auto& b : stream) b = static_cast<std::uint8_t>(rng());
    }
    Parser whole, chunked;
    Collected a, b;
    whole.Feed(stream, a.Fn());
    for (std::size_t at = 0; at < stream.size();) {
      const std::size_t n = std::min<std::size_t>(stream.size() - at, 1 + rng() % 64);
      chunked.Feed(std::span(stream).subspan(at, n), b.Fn());
      at += n;
    }
    const ParserStats& s = whole.stats();
    ASSERT_TRUE(SameFrames(a.frames, b.frames)) << "trial " << trial;
    ASSERT_EQ(s, chunked.stats()) << "trial " << trial;
    ASSERT_EQ(s.frames, a.frames.size());
    ASSERT_LE(s.v1_frames, s.frames);
    ASSERT_LE(s.signed_frames, s.frames);
    // Every bad frame loses at least its start marker; every frame takes at least 8 bytes.
    ASSERT_GE(s.bytes_skipped, s.bad_crc + s.bad_length + s.bad_incompat);
    ASSERT_LE(s.bytes_skipped + 8 * (s.frames + s.unknown_id), stream.size());
    for (const RawFrame& f : a.frames) {
      const MessageInfo* info = FindMessage(f.msgid);
      ASSERT_NE(info, nullptr);
      ASSERT_EQ(f.payload.size(), info->max_length);
    }
    total_frames += s.frames;
    total_bad += s.bad_crc + s.bad_length + s.bad_incompat;
  }
  // The streams did exercise both outcomes.
  EXPECT_GT(total_frames, 2000u);
  EXPECT_GT(total_bad, 1000u);
}

}  // namespace
}  // namespace vigil::mavlink
