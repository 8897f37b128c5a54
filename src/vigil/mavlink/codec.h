// MAVLink framing: the CRC, the table of messages vigil knows, the MAVLink 2 frame writer and an
// incremental parser of MAVLink 2 (and, on input, MAVLink 1) byte streams. Written from the
// published message definitions (common.xml and its includes); messages.h maps the payloads onto
// structs. No I/O, no threads, no allocation beyond the frames handed out.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <span>
#include <vector>

namespace vigil::mavlink {

inline constexpr std::uint8_t kMagicV2 = 0xFD, kMagicV1 = 0xFE;
/// Frame sizes: header after the start marker included, checksum 2 bytes, signature 13 bytes.
inline constexpr std::size_t kHeaderLengthV2 = 10, kHeaderLengthV1 = 6, kChecksumLength = 2,
                             kSignatureLength = 13, kMaxPayloadLength = 255;
inline constexpr std::size_t kMaxFrameLength =
    kHeaderLengthV2 + kMaxPayloadLength + kChecksumLength + kSignatureLength;  // 280
/// incompat_flags bit of a signed MAVLink 2 frame (the only incompatibility flag defined).
inline constexpr std::uint8_t kIncompatSigned = 0x01;

/// One step of CRC-16/MCRF4XX: `crc` after `byte`. constexpr so that CRC_EXTRA is computed at
/// compile time from the field lists of messages.h.
constexpr std::uint16_t Crc16Accumulate(std::uint8_t byte, std::uint16_t crc) {
  // The byte-wise form of the reflected polynomial 0x1021 (0x8408).
  std::uint8_t t = byte ^ static_cast<std::uint8_t>(crc & 0xFF);
  t ^= static_cast<std::uint8_t>(t << 4);
  return static_cast<std::uint16_t>((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4));
}

/// CRC-16/MCRF4XX (X.25 as MAVLink uses it: poly 0x1021 reflected, init 0xFFFF, no final xor),
/// accumulated: pass the previous result as `crc` to continue over more bytes.
std::uint16_t Crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF);

/// A message vigil knows: id, name, CRC_EXTRA, payload length without extensions (min) and with
/// (max).
struct MessageInfo {
  std::uint32_t id;
  const char* name;
  std::uint8_t crc_extra;
  std::uint8_t min_length;
  std::uint8_t max_length;
};

/// The entry of `id`; nullptr when unknown. The table is derived from the structs of messages.h
/// (and defined in messages.cc).
const MessageInfo* FindMessage(std::uint32_t id);
/// Every known message, by increasing id.
std::span<const MessageInfo> KnownMessages();

struct Header {
  std::uint8_t seq = 0;
  std::uint8_t sysid = 1;
  std::uint8_t compid = 1;
  bool operator==(const Header&) const = default;
};

struct RawFrame {
  Header header;
  std::uint32_t msgid = 0;
  std::vector<std::uint8_t> payload;  ///< zero-padded to the message's max_length
  bool v1 = false;                    ///< received as a MAVLink 1 frame
};

/// A v2 frame (incompat_flags 0, compat 0, no signature) of `payload` (full length; a shorter one
/// counts as zero-padded); trailing zero bytes of the payload are truncated as MAVLink 2 requires
/// (at least one byte kept). Throws std::invalid_argument for an unknown id or a payload longer
/// than the message's max_length.
std::vector<std::uint8_t> EncodeFrame(const Header& header, std::uint32_t msgid,
                                      std::span<const std::uint8_t> payload);

struct ParserStats {
  std::uint64_t frames = 0;         ///< good frames of known messages handed out
  std::uint64_t bad_crc = 0;        ///< checksum mismatch (includes truncated frames that run
                                    ///< into the next)
  std::uint64_t bad_length = 0;     ///< payload longer than the known message's max_length
  std::uint64_t unknown_id = 0;     ///< good framing but an id vigil does not know (skipped whole,
                                    ///< CRC cannot be checked; not counted in bytes_skipped)
  std::uint64_t signed_frames = 0;  ///< v2 frames with the signing flag: signature skipped, frame
                                    ///< accepted (also counted in frames)
  std::uint64_t bad_incompat = 0;   ///< incompat flags other than signing: frame skipped
  std::uint64_t v1_frames = 0;      ///< MAVLink 1 frames accepted (also counted in frames)
  std::uint64_t bytes_skipped = 0;  ///< bytes discarded while hunting for a start marker or after
                                    ///< a bad frame (its start marker included)
  bool operator==(const ParserStats&) const = default;
};

/// Incremental parser: bytes in any chunking (one at a time or many frames at once) give the same
/// frames. Never throws (unless `on_frame` does), never reads past its input, bounded memory (one
/// frame of at most kMaxFrameLength bytes buffered). On a bad frame it resynchronises from the
/// byte after the bad frame's start marker (so a good frame that began inside a corrupted one is
/// still found; it comes out once the bad one's claimed length has arrived, at most 280 bytes
/// later). The checksum of a frame is checked once all of it has arrived; the signature of a
/// signed frame is skipped, not verified.
class Parser {
 public:
  using FrameFn = std::function<void(const RawFrame&)>;

  /// Parses `bytes` after those of earlier calls; calls `on_frame` (if set) for every good frame of
  /// a known message, in stream order. A frame still incomplete at the end waits for the next call.
  void Feed(std::span<const std::uint8_t> bytes, const FrameFn& on_frame);
  const ParserStats& stats() const { return stats_; }

 private:
  enum class Step { kNeedMore, kDropped, kConsumed };
  // Decides about the frame starting at buffer_[0] (a start marker).
  Step Examine(const FrameFn& on_frame);
  void Discard(std::size_t count);  // drops buffer_[0, count)

  std::array<std::uint8_t, kMaxFrameLength> buffer_{};
  std::size_t size_ = 0;
  ParserStats stats_;
};

}  // namespace vigil::mavlink
