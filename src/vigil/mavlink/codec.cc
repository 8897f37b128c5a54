#include "vigil/mavlink/codec.h"

#include <algorithm>
#include <stdexcept>
#include <string>

namespace vigil::mavlink {
namespace {

bool IsMagic(std::uint8_t byte) { return byte == kMagicV2 || byte == kMagicV1; }

}  // namespace

std::uint16_t Crc16(std::span<const std::uint8_t> bytes, std::uint16_t crc) {
  for (const std::uint8_t b : bytes) crc = Crc16Accumulate(b, crc);
  return crc;
}

std::vector<std::uint8_t> EncodeFrame(const Header& header, std::uint32_t msgid,
                                      std::span<const std::uint8_t> payload) {
  const MessageInfo* info = FindMessage(msgid);
  if (info == nullptr) {
    throw std::invalid_argument("mavlink: unknown message id " + std::to_string(msgid));
  }
  if (payload.size() > info->max_length) {
    throw std::invalid_argument("mavlink: payload of " + std::string(info->name) + " has " +
                                std::to_string(payload.size()) + " bytes, at most " +
                                std::to_string(info->max_length) + " allowed");
  }
  // MAVLink 2 drops the trailing zero bytes; the receiver pads them back. One byte stays.
  std::size_t length = payload.size();
  while (length > 1 && payload[length - 1] == 0) --length;
  std::vector<std::uint8_t> frame;
  frame.reserve(kHeaderLengthV2 + std::max<std::size_t>(length, 1) + kChecksumLength);
  frame.push_back(kMagicV2);
  frame.push_back(static_cast<std::uint8_t>(std::max<std::size_t>(length, 1)));
  frame.push_back(0);  // incompat_flags
  frame.push_back(0);  // compat_flags
  frame.push_back(header.seq);
  frame.push_back(header.sysid);
  frame.push_back(header.compid);
  frame.push_back(static_cast<std::uint8_t>(msgid & 0xFF));
  frame.push_back(static_cast<std::uint8_t>((msgid >> 8) & 0xFF));
  frame.push_back(static_cast<std::uint8_t>((msgid >> 16) & 0xFF));
  frame.insert(frame.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(length));
  if (length == 0) frame.push_back(0);  // an empty payload: the one kept byte is a zero
  std::uint16_t crc = Crc16(std::span(frame).subspan(1));
  crc = Crc16Accumulate(info->crc_extra, crc);
  frame.push_back(static_cast<std::uint8_t>(crc & 0xFF));
  frame.push_back(static_cast<std::uint8_t>(crc >> 8));
  return frame;
}

void Parser::Feed(std::span<const std::uint8_t> bytes, const FrameFn& on_frame) {
  // One byte at a time into the buffer, decided as soon as it can be: every decision depends on
  // the buffered bytes only, so the chunking of the input cannot change the outcome.
  for (const std::uint8_t byte : bytes) {
    if (size_ == 0 && !IsMagic(byte)) {
      ++stats_.bytes_skipped;
      continue;
    }
    buffer_[size_++] = byte;
    while (size_ > 0) {
      if (!IsMagic(buffer_[0])) {
        const auto held = std::span(buffer_).first(size_);
        const auto skip = static_cast<std::size_t>(std::find_if(held.begin(), held.end(), IsMagic) -
                                                   held.begin());
        stats_.bytes_skipped += skip;
        Discard(skip);
        continue;
      }
      if (Examine(on_frame) == Step::kNeedMore) break;
    }
  }
}

Parser::Step Parser::Examine(const FrameFn& on_frame) {
  const bool v1 = buffer_[0] == kMagicV1;
  const std::size_t header_length = v1 ? kHeaderLengthV1 : kHeaderLengthV2;
  if (size_ < header_length) return Step::kNeedMore;

  // A bad frame loses its start marker only: the search for the next one starts right after it.
  const auto drop = [this](std::uint64_t& counter) {
    ++counter;
    ++stats_.bytes_skipped;
    Discard(1);
    return Step::kDropped;
  };
  const std::size_t length = buffer_[1];
  const std::uint8_t incompat = v1 ? 0 : buffer_[2];
  if ((incompat & ~kIncompatSigned) != 0) return drop(stats_.bad_incompat);
  const std::uint32_t msgid = v1 ? buffer_[5]
                                 : static_cast<std::uint32_t>(buffer_[7]) |
                                       static_cast<std::uint32_t>(buffer_[8]) << 8 |
                                       static_cast<std::uint32_t>(buffer_[9]) << 16;
  const MessageInfo* info = FindMessage(msgid);
  if (info != nullptr && length > info->max_length) return drop(stats_.bad_length);

  const bool is_signed = (incompat & kIncompatSigned) != 0;
  const std::size_t total =
      header_length + length + kChecksumLength + (is_signed ? kSignatureLength : 0);
  if (size_ < total) return Step::kNeedMore;
  if (info == nullptr) {
    // Framing looks right but without CRC_EXTRA the checksum cannot be checked: skip it whole,
    // trusting its length, as a router passing it on would.
    ++stats_.unknown_id;
    Discard(total);
    return Step::kConsumed;
  }
  const std::size_t crc_at = header_length + length;
  std::uint16_t crc = Crc16(std::span(buffer_).subspan(1, crc_at - 1));
  crc = Crc16Accumulate(info->crc_extra, crc);
  const auto received = static_cast<std::uint16_t>(buffer_[crc_at] | buffer_[crc_at + 1] << 8);
  if (crc != received) return drop(stats_.bad_crc);

  RawFrame frame;
  frame.v1 = v1;
  frame.msgid = msgid;
  frame.header =
      v1 ? Header{buffer_[2], buffer_[3], buffer_[4]} : Header{buffer_[4], buffer_[5], buffer_[6]};
  frame.payload.assign(info->max_length, 0);
  std::copy_n(buffer_.begin() + static_cast<std::ptrdiff_t>(header_length), length,
              frame.payload.begin());
  ++stats_.frames;
  if (v1) ++stats_.v1_frames;
  if (is_signed) ++stats_.signed_frames;
  Discard(total);  // before the callback, so that the parser is consistent if it throws
  if (on_frame) on_frame(frame);
  return Step::kConsumed;
}

void Parser::Discard(std::size_t count) {
  std::copy(buffer_.begin() + static_cast<std::ptrdiff_t>(count),
            buffer_.begin() + static_cast<std::ptrdiff_t>(size_), buffer_.begin());
  size_ -= count;
}

}  // namespace vigil::mavlink
