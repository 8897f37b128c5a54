// Byte transports of a MAVLink connection (issue 16): UDP datagrams and a serial device. A link
// reads whatever bytes have arrived (waiting at most a timeout) and writes whole buffers; framing
// is the codec's (mavlink/codec.h). Errors of the operating system throw InputError naming the
// endpoint and the system's reason; nothing here prints.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

namespace vigil {

/// Where a link goes: "udp:HOST:PORT" or "serial:DEVICE[:BAUD]" (a bare "/dev/..." path is a
/// serial device too). HOST is a numeric IPv4 address or "localhost".
struct Endpoint {
  enum class Kind { kUdp, kSerial };
  Kind kind = Kind::kUdp;
  std::string host;        ///< udp: the IPv4 address
  std::uint16_t port = 0;  ///< udp
  std::string device;      ///< serial: the device path
  int baud = 57600;        ///< serial: the line speed
  std::string text;        ///< as given, for messages
};

/// Parses an endpoint; throws InputError "<where>: ..." naming what is wrong.
Endpoint ParseEndpoint(const std::string& text, const std::string& where);

/// Read and Write may be called from two threads (one each).
class ByteLink {
 public:
  virtual ~ByteLink() = default;
  /// Appends the bytes that arrive within `timeout_ms` (0: only what is there) to `out`; returns
  /// how many. A UDP link returns one datagram per call.
  virtual std::size_t Read(std::vector<std::uint8_t>& out, int timeout_ms) = 0;
  /// Sends `bytes` (one datagram on UDP); false when there is nobody to send to yet (a listening
  /// UDP link before the first datagram arrived). Throws InputError on a system error other than
  /// a full buffer, which counts as a drop (dropped()).
  virtual bool Write(std::span<const std::uint8_t> bytes) = 0;
  /// Writes that the operating system refused for lack of buffer space.
  virtual std::uint64_t dropped() const = 0;
  virtual const Endpoint& endpoint() const = 0;
};

/// The companion's side: binds the UDP port (and answers the sender of the last datagram, or
/// `send_to` when given), or opens the serial device.
std::unique_ptr<ByteLink> OpenListening(const Endpoint& endpoint,
                                        const std::optional<Endpoint>& send_to = std::nullopt);
/// The autopilot's side (vigil replay): sends to the UDP endpoint from an ephemeral port and
/// reads what comes back to it, or opens the serial device.
std::unique_ptr<ByteLink> OpenConnecting(const Endpoint& endpoint);

}  // namespace vigil
