#include "vigil/mavlink/messages.h"

#include <algorithm>
#include <bit>
#include <type_traits>
#include <utility>

namespace vigil::mavlink {
namespace {

// The unsigned integer holding the bits of a field element (std::bit_cast: copies bytes, so the
// host's alignment and float representation do not matter; the shifts make it little-endian).
template <class T>
using Bits = std::conditional_t<
    sizeof(T) == 1, std::uint8_t,
    std::conditional_t<sizeof(T) == 2, std::uint16_t,
                       std::conditional_t<sizeof(T) == 4, std::uint32_t, std::uint64_t>>>;

// Sums the payload lengths and feeds the CRC_EXTRA seed: the message name and, for every field
// before the extensions in wire order, "type name " and the array length as one byte.
struct Layout {
  std::uint16_t crc = 0xFFFF;
  std::size_t min_length = 0;
  std::size_t max_length = 0;

  constexpr void Add(std::string_view text) {
    for (const char c : text) crc = Crc16Accumulate(static_cast<std::uint8_t>(c), crc);
    crc = Crc16Accumulate(static_cast<std::uint8_t>(' '), crc);
  }
  template <class T>
  constexpr void operator()(std::string_view name, T&, bool extension) {
    using E = typename detail::Element<T>::type;
    constexpr std::size_t count = detail::Element<T>::kCount;
    constexpr std::size_t bytes = sizeof(E) * (count == 0 ? 1 : count);
    max_length += bytes;
    if (extension) return;
    min_length += bytes;
    Add(detail::kTypeName<E>);
    Add(name);
    if (count != 0) crc = Crc16Accumulate(static_cast<std::uint8_t>(count), crc);
  }
};

template <class M>
constexpr MessageInfo InfoOf() {
  static_assert(std::is_trivially_copyable_v<M>);
  M m{};
  Layout layout;
  layout.Add(M::kName);
  ForEachWireField(m, layout);
  return {M::kId, M::kName, static_cast<std::uint8_t>((layout.crc & 0xFF) ^ (layout.crc >> 8)),
          static_cast<std::uint8_t>(layout.min_length),
          static_cast<std::uint8_t>(layout.max_length)};
}

template <std::size_t... I>
constexpr auto MakeTable(std::index_sequence<I...>) {
  return std::array<MessageInfo, sizeof...(I)>{InfoOf<std::variant_alternative_t<I, Message>>()...};
}
constexpr auto kTable = MakeTable(std::make_index_sequence<std::variant_size_v<Message>>());

constexpr bool IdsIncrease() {
  for (std::size_t i = 1; i < kTable.size(); ++i) {
    if (kTable[i - 1].id >= kTable[i].id) return false;
  }
  return true;
}
static_assert(IdsIncrease(), "Message lists its alternatives by increasing id");
static_assert(kTable[0].crc_extra == 50 && kTable[0].max_length == 9,
              "HEARTBEAT: the CRC_EXTRA and length every MAVLink implementation shares");

// Writes the fields, in wire order, into a payload of max_length bytes.
struct Writer {
  std::span<std::uint8_t> out;
  std::size_t at = 0;

  template <class E>
  void Put(E value) {
    const auto bits = std::bit_cast<Bits<E>>(value);
    for (std::size_t i = 0; i < sizeof(E); ++i)
      out[at++] = static_cast<std::uint8_t>(bits >> (8 * i));
  }
  template <class T>
  void operator()(std::string_view, T& field, bool) {
    if constexpr (detail::Element<T>::kCount == 0) {
      Put(field);
    } else {
      for (const auto element : field) Put(element);
    }
  }
};

// Reads the fields, in wire order, from a payload; bytes past its end count as zero.
struct Reader {
  std::span<const std::uint8_t> in;
  std::size_t at = 0;

  template <class E>
  E Get() {
    Bits<E> bits = 0;
    for (std::size_t i = 0; i < sizeof(E); ++i, ++at) {
      if (at < in.size()) bits |= static_cast<Bits<E>>(static_cast<Bits<E>>(in[at]) << (8 * i));
    }
    return std::bit_cast<E>(bits);
  }
  template <class T>
  void operator()(std::string_view, T& field, bool) {
    if constexpr (detail::Element<T>::kCount == 0) {
      field = Get<T>();
    } else {
      for (auto& element : field) element = Get<typename detail::Element<T>::type>();
    }
  }
};

template <std::size_t I = 0>
std::optional<Message> DecodeAs(const RawFrame& frame) {
  if constexpr (I == std::variant_size_v<Message>) {
    return std::nullopt;
  } else {
    using M = std::variant_alternative_t<I, Message>;
    if (frame.msgid != M::kId) return DecodeAs<I + 1>(frame);
    M m;
    Reader reader{frame.payload};
    ForEachWireField(m, reader);
    return Message(std::in_place_index<I>, m);
  }
}

}  // namespace

std::span<const MessageInfo> KnownMessages() { return kTable; }

const MessageInfo* FindMessage(std::uint32_t id) {
  const auto* it = std::lower_bound(kTable.begin(), kTable.end(), id,
                                    [](const MessageInfo& m, std::uint32_t v) { return m.id < v; });
  return it != kTable.end() && it->id == id ? &*it : nullptr;
}

std::uint32_t IdOf(const Message& m) {
  return std::visit([](const auto& msg) { return std::decay_t<decltype(msg)>::kId; }, m);
}

std::vector<std::uint8_t> Encode(const Message& m, const Header& header) {
  return std::visit(
      [&](const auto& msg) {
        using M = std::decay_t<decltype(msg)>;
        auto fields = msg;  // Visit hands out mutable references; the writer only reads them
        std::array<std::uint8_t, kMaxPayloadLength> payload{};
        Writer writer{payload};
        ForEachWireField(fields, writer);
        return EncodeFrame(header, M::kId, std::span(payload).first(writer.at));
      },
      m);
}

std::optional<Message> Decode(const RawFrame& frame) { return DecodeAs(frame); }

std::vector<Received> Receive(Parser& parser, std::span<const std::uint8_t> bytes) {
  std::vector<Received> out;
  parser.Feed(bytes, [&](const RawFrame& frame) {
    if (auto message = Decode(frame)) out.push_back({frame.header, std::move(*message)});
  });
  return out;
}

}  // namespace vigil::mavlink
