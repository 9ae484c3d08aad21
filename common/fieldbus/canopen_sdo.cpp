#include "common/fieldbus/canopen_sdo.hpp"

#include "common/fieldbus/cia402.hpp"

namespace coweld::cia402 {

namespace {

CanFrame sdo_frame(std::uint16_t id, std::uint8_t cmd, std::uint16_t index, std::uint8_t sub) noexcept {
  CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data[0] = cmd;
  store_le16(&f.data[1], index);
  f.data[3] = sub;
  return f;
}

constexpr std::uint8_t kAbortCommandSpecifier = 0x80;  // either side

std::uint8_t value_size(std::uint8_t size) noexcept { return size == 1 || size == 2 ? size : 4; }

std::uint32_t low_bytes(const std::uint8_t* p, std::uint8_t n) noexcept {
  std::uint32_t v = 0;
  for (std::uint8_t i = 0; i < n; ++i) v |= static_cast<std::uint32_t>(p[i]) << (8 * i);
  return v;
}

}  // namespace

const char* describe_sdo_abort(std::uint32_t code) noexcept {
  switch (code) {
    case kAbortToggle: return "toggle bit not alternated";
    case kAbortTimeout: return "SDO protocol timed out";
    case kAbortCommand: return "client/server command specifier not valid or unknown";
    case kAbortUnsupported: return "unsupported access to an object";
    case kAbortWriteOnly: return "attempt to read a write only object";
    case kAbortReadOnly: return "attempt to write a read only object";
    case kAbortNoObject: return "object does not exist in the object dictionary";
    case kAbortNotMappable: return "object cannot be mapped to the PDO";
    case kAbortPdoLength: return "mapped objects exceed the PDO length";
    case 0x06040043: return "general parameter incompatibility";
    case 0x06040047: return "general internal incompatibility in the device";
    case 0x06060000: return "access failed due to a hardware error";
    case kAbortLength: return "data type does not match, length of service parameter does not match";
    case 0x06070012: return "data type does not match, length of service parameter too high";
    case 0x06070013: return "data type does not match, length of service parameter too low";
    case kAbortNoSubindex: return "sub-index does not exist";
    case kAbortValueRange: return "invalid value for parameter";
    case 0x06090031: return "value of parameter written too high";
    case 0x06090032: return "value of parameter written too low";
    case kAbortGeneral: return "general error";
    case 0x08000020: return "data cannot be transferred or stored to the application";
    case 0x08000021: return "data cannot be transferred because of local control";
    case kAbortDeviceState: return "data cannot be transferred because of the present device state";
    default: return "unknown abort code";
  }
}

std::optional<SdoServerReply> parse_sdo_server_reply(const CanFrame& f) noexcept {
  if (f.dlc != 8 || f.error) return std::nullopt;
  SdoServerReply r;
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t scs = cmd >> 5;
  r.index = load_le16(&f.data[1]);
  r.subindex = f.data[3];
  if (cmd == kAbortCommandSpecifier) {
    r.kind = SdoReplyKind::kAbort;
    r.abort_code = load_le32(&f.data[4]);
    return r;
  }
  if (scs == 3) {  // download initiate response
    r.kind = SdoReplyKind::kDownloadAck;
    return r;
  }
  if (scs == 2) {  // upload initiate response
    const bool expedited = cmd & 0x02;
    const bool size_indicated = cmd & 0x01;
    if (expedited) {
      r.kind = SdoReplyKind::kUploadExpedited;
      const std::uint8_t n = size_indicated ? static_cast<std::uint8_t>(4 - ((cmd >> 2) & 0x03)) : 4;
      r.size = n;
      r.value = low_bytes(&f.data[4], n);
    } else {
      r.kind = SdoReplyKind::kUploadSegmented;
      r.size = size_indicated ? load_le32(&f.data[4]) : 0;
    }
    return r;
  }
  if (scs == 0) {  // upload segment response
    r.kind = SdoReplyKind::kUploadSegment;
    r.index = 0;
    r.subindex = 0;
    r.toggle = cmd & 0x10;
    r.last = cmd & 0x01;
    r.n = static_cast<std::uint8_t>(7 - ((cmd >> 1) & 0x07));
    for (std::uint8_t i = 0; i < r.n; ++i) r.data[i] = f.data[1 + i];
    return r;
  }
  return std::nullopt;
}

std::optional<SdoClientRequest> parse_sdo_client_request(const CanFrame& f) noexcept {
  if (f.dlc != 8 || f.error) return std::nullopt;
  SdoClientRequest r;
  const std::uint8_t cmd = f.data[0];
  const std::uint8_t ccs = cmd >> 5;
  r.index = load_le16(&f.data[1]);
  r.subindex = f.data[3];
  if (cmd == kAbortCommandSpecifier) {
    r.kind = SdoRequestKind::kAbort;
    r.abort_code = load_le32(&f.data[4]);
    return r;
  }
  switch (ccs) {
    case 1: {  // download initiate
      if (cmd & 0x02) {
        r.kind = SdoRequestKind::kDownloadExpedited;
        r.size = (cmd & 0x01) ? static_cast<std::uint8_t>(4 - ((cmd >> 2) & 0x03)) : 0;
        r.value = low_bytes(&f.data[4], r.size == 0 ? 4 : r.size);
      } else {
        r.kind = SdoRequestKind::kDownloadSegmented;
      }
      return r;
    }
    case 2: r.kind = SdoRequestKind::kUploadInitiate; return r;
    case 3:
      r.kind = SdoRequestKind::kUploadSegment;
      r.toggle = cmd & 0x10;
      r.index = 0;
      r.subindex = 0;
      return r;
    default: r.kind = SdoRequestKind::kOther; return r;
  }
}

CanFrame make_sdo_download(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t value,
                           std::uint8_t size) noexcept {
  const std::uint8_t n = value_size(size);
  const auto cmd = static_cast<std::uint8_t>(0x23 | ((4 - n) << 2));
  CanFrame f = sdo_frame(cob_sdo_rx(node), cmd, index, subindex);
  for (std::uint8_t i = 0; i < n; ++i) f.data[4 + i] = static_cast<std::uint8_t>(value >> (8 * i));
  return f;
}

CanFrame make_sdo_upload_request(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept {
  return sdo_frame(cob_sdo_rx(node), 0x40, index, subindex);
}

CanFrame make_sdo_upload_segment_request(std::uint8_t node, bool toggle) noexcept {
  CanFrame f = sdo_frame(cob_sdo_rx(node), static_cast<std::uint8_t>(0x60 | (toggle ? 0x10 : 0)), 0, 0);
  return f;
}

CanFrame make_sdo_client_abort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                               std::uint32_t code) noexcept {
  CanFrame f = sdo_frame(cob_sdo_rx(node), kAbortCommandSpecifier, index, subindex);
  store_le32(&f.data[4], code);
  return f;
}

CanFrame make_sdo_download_ack(std::uint8_t node, std::uint16_t index, std::uint8_t subindex) noexcept {
  return sdo_frame(cob_sdo_tx(node), 0x60, index, subindex);
}

CanFrame make_sdo_abort(std::uint8_t node, std::uint16_t index, std::uint8_t subindex, std::uint32_t code) noexcept {
  CanFrame f = sdo_frame(cob_sdo_tx(node), kAbortCommandSpecifier, index, subindex);
  store_le32(&f.data[4], code);
  return f;
}

CanFrame make_sdo_upload_expedited(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                   std::uint32_t value, std::uint8_t size) noexcept {
  const std::uint8_t n = value_size(size);
  const auto cmd = static_cast<std::uint8_t>(0x43 | ((4 - n) << 2));
  CanFrame f = sdo_frame(cob_sdo_tx(node), cmd, index, subindex);
  for (std::uint8_t i = 0; i < n; ++i) f.data[4 + i] = static_cast<std::uint8_t>(value >> (8 * i));
  return f;
}

CanFrame make_sdo_upload_segmented(std::uint8_t node, std::uint16_t index, std::uint8_t subindex,
                                   std::uint32_t total_size) noexcept {
  CanFrame f = sdo_frame(cob_sdo_tx(node), 0x41, index, subindex);
  store_le32(&f.data[4], total_size);
  return f;
}

CanFrame make_sdo_upload_segment(std::uint8_t node, bool toggle, const std::uint8_t* data, std::size_t n,
                                 bool last) noexcept {
  if (n > 7) n = 7;
  CanFrame f;
  f.id = cob_sdo_tx(node);
  f.dlc = 8;
  f.data[0] = static_cast<std::uint8_t>((toggle ? 0x10 : 0) | ((7 - n) << 1) | (last ? 0x01 : 0));
  for (std::size_t i = 0; i < n; ++i) f.data[1 + i] = data[i];
  return f;
}

}  // namespace coweld::cia402
