// MAVLink parser and codec (mavlink/codec.h, mavlink/messages.h): any bytes, in two chunkings
// that must agree; every frame decoded, re-encoded and parsed again to the same payload.
#include <algorithm>
#include <cstdlib>
#include <span>
#include <vector>

#include "vigil/mavlink/messages.h"

namespace {

using vigil::mavlink::RawFrame;

void Require(bool condition) {
  if (!condition) std::abort();
}

bool Same(const RawFrame& a, const RawFrame& b) {
  return a.header == b.header && a.msgid == b.msgid && a.payload == b.payload && a.v1 == b.v1;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace vigil::mavlink;
  const std::span<const std::uint8_t> bytes(data, size);

  Parser whole;
  std::vector<RawFrame> frames;
  whole.Feed(bytes, [&](const RawFrame& f) { frames.push_back(f); });

  // The same bytes in chunks whose sizes come from the input itself (1 to 16 bytes).
  Parser chunked;
  std::vector<RawFrame> chunked_frames;
  for (std::size_t at = 0; at < size;) {
    const std::size_t n = std::min<std::size_t>(size - at, 1 + data[at] % 16);
    chunked.Feed(bytes.subspan(at, n), [&](const RawFrame& f) { chunked_frames.push_back(f); });
    at += n;
  }
  Require(whole.stats() == chunked.stats());
  Require(frames.size() == chunked_frames.size());
  Require(whole.stats().frames == frames.size());
  for (std::size_t i = 0; i < frames.size(); ++i) Require(Same(frames[i], chunked_frames[i]));

  for (const RawFrame& frame : frames) {
    const MessageInfo* info = FindMessage(frame.msgid);
    Require(info != nullptr && frame.payload.size() == info->max_length);
    const auto message = Decode(frame);
    Require(message.has_value() && IdOf(*message) == frame.msgid);
    // Re-encoded (always as MAVLink 2), the message parses back to the same padded payload.
    Parser again;
    std::vector<RawFrame> back;
    again.Feed(Encode(*message, frame.header), [&](const RawFrame& f) { back.push_back(f); });
    Require(back.size() == 1 && again.stats().frames == 1);
    Require(back[0].header == frame.header && back[0].msgid == frame.msgid && !back[0].v1);
    Require(back[0].payload == frame.payload);
  }
  return 0;
}
