// The thrift compact protocol: zigzag varints, delta-coded field ids, packed list headers.
#include "interop/thrift.h"

#include <cstring>
#include <stdexcept>

namespace d3p::interop::parquet::internal {
namespace {

int64_t Unzigzag(uint64_t v) { return static_cast<int64_t>(v >> 1) ^ -static_cast<int64_t>(v & 1); }
uint64_t Zigzag(int64_t v) {
  return (static_cast<uint64_t>(v) << 1) ^ static_cast<uint64_t>(v >> 63);
}

}  // namespace

void ThriftReader::Expect(bool ok, const char* what) const {
  if (!ok) throw std::runtime_error(std::string("thrift: ") + what);
}

uint8_t ThriftReader::Byte() {
  Expect(p_ < end_, "truncated (read past the end)");
  return *p_++;
}

uint64_t ThriftReader::Varint() {
  uint64_t v = 0;
  for (int shift = 0; shift < 70; shift += 7) {
    uint8_t b = Byte();
    v |= static_cast<uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) return v;
  }
  Expect(false, "varint longer than 10 bytes");
  return 0;
}

void ThriftReader::BeginStruct() {
  Expect(last_id_.size() < kMaxDepth, "structs nested too deeply");
  last_id_.push_back(0);
}

void ThriftReader::EndStruct() { last_id_.pop_back(); }

bool ThriftReader::NextField(int16_t* id, TType* type) {
  uint8_t b = Byte();
  if ((b & 0x0f) == 0) return false;
  Expect((b & 0x0f) <= static_cast<uint8_t>(TType::kStruct), "unknown field type");
  *type = static_cast<TType>(b & 0x0f);
  int delta = b >> 4;
  if (delta) {
    *id = static_cast<int16_t>(last_id_.back() + delta);
  } else {
    int64_t v = Unzigzag(Varint());
    Expect(v >= INT16_MIN && v <= INT16_MAX, "field id out of range");
    *id = static_cast<int16_t>(v);
  }
  last_id_.back() = *id;
  return true;
}

bool ThriftReader::ReadBool(TType type) {
  Expect(type == TType::kTrue || type == TType::kFalse, "expected a bool field");
  return type == TType::kTrue;
}

int64_t ThriftReader::ReadVarInt(TType type) {
  if (type == TType::kByte) return static_cast<int8_t>(Byte());
  Expect(type == TType::kI16 || type == TType::kI32 || type == TType::kI64,
         "expected an integer field");
  return Unzigzag(Varint());
}

int32_t ThriftReader::ReadI32(TType type) {
  int64_t v = ReadVarInt(type);
  Expect(v >= INT32_MIN && v <= INT32_MAX, "i32 value out of range");
  return static_cast<int32_t>(v);
}

double ThriftReader::ReadDouble() {
  Expect(end_ - p_ >= 8, "truncated double");
  double d;
  std::memcpy(&d, p_, 8);
  p_ += 8;
  return d;
}

std::string ThriftReader::ReadBinary() {
  uint64_t n = Varint();
  Expect(n <= static_cast<uint64_t>(end_ - p_), "binary length past the end");
  std::string s(reinterpret_cast<const char*>(p_), n);
  p_ += n;
  return s;
}

void ThriftReader::ReadListHeader(TType* elem, uint32_t* count) {
  uint8_t b = Byte();
  uint64_t n = b >> 4;
  if (n == 15) n = Varint();
  *elem = static_cast<TType>(b & 0x0f);
  Expect((b & 0x0f) != 0 && (b & 0x0f) <= static_cast<uint8_t>(TType::kStruct),
         "unknown list element type");
  Expect(n <= static_cast<uint64_t>(end_ - p_), "list longer than the bytes left");
  *count = static_cast<uint32_t>(n);
}

bool ThriftReader::ReadListBool() { return Byte() == 1; }

void ThriftReader::Skip(TType type) { SkipDepth(type, static_cast<int>(last_id_.size())); }

void ThriftReader::SkipDepth(TType type, int depth) {
  Expect(depth < kMaxDepth, "values nested too deeply");
  switch (type) {
    case TType::kTrue:
    case TType::kFalse:
      return;  // a bool field's value is in its type
    case TType::kByte:
      Byte();
      return;
    case TType::kI16:
    case TType::kI32:
    case TType::kI64:
      Varint();
      return;
    case TType::kDouble:
      ReadDouble();
      return;
    case TType::kBinary: {
      uint64_t n = Varint();
      Expect(n <= static_cast<uint64_t>(end_ - p_), "binary length past the end");
      p_ += n;
      return;
    }
    case TType::kList:
    case TType::kSet: {
      TType elem;
      uint32_t n;
      ReadListHeader(&elem, &n);
      for (uint32_t i = 0; i < n; ++i) {
        if (elem == TType::kTrue || elem == TType::kFalse)
          Byte();
        else
          SkipDepth(elem, depth + 1);
      }
      return;
    }
    case TType::kMap: {
      uint64_t n = Varint();
      if (n == 0) return;
      uint8_t kv = Byte();
      Expect(n <= static_cast<uint64_t>(end_ - p_), "map longer than the bytes left");
      TType k = static_cast<TType>(kv >> 4), v = static_cast<TType>(kv & 0x0f);
      Expect((kv >> 4) != 0 && (kv >> 4) <= 12 && (kv & 0x0f) != 0 && (kv & 0x0f) <= 12,
             "unknown map element type");
      for (uint64_t i = 0; i < n; ++i) {
        for (TType t : {k, v}) {
          if (t == TType::kTrue || t == TType::kFalse)
            Byte();
          else
            SkipDepth(t, depth + 1);
        }
      }
      return;
    }
    case TType::kStruct: {
      BeginStruct();
      int16_t id;
      TType t;
      while (NextField(&id, &t)) SkipDepth(t, depth + 1);
      EndStruct();
      return;
    }
    default:
      Expect(false, "unknown type");
  }
}

void ThriftWriter::Varint(uint64_t v) {
  while (v >= 0x80) {
    out_.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out_.push_back(static_cast<char>(v));
}

void ThriftWriter::BeginStruct() { last_id_.push_back(0); }

void ThriftWriter::EndStruct() {
  out_.push_back(0);
  last_id_.pop_back();
}

void ThriftWriter::FieldHeader(int16_t id, TType type) {
  int delta = id - last_id_.back();
  if (delta > 0 && delta <= 15) {
    out_.push_back(static_cast<char>((delta << 4) | static_cast<int>(type)));
  } else {
    out_.push_back(static_cast<char>(type));
    Varint(Zigzag(id));
  }
  last_id_.back() = id;
}

void ThriftWriter::FieldBool(int16_t id, bool v) {
  FieldHeader(id, v ? TType::kTrue : TType::kFalse);
}
void ThriftWriter::FieldByte(int16_t id, int8_t v) {
  FieldHeader(id, TType::kByte);
  out_.push_back(static_cast<char>(v));
}
void ThriftWriter::FieldI32(int16_t id, int32_t v) {
  FieldHeader(id, TType::kI32);
  Varint(Zigzag(v));
}
void ThriftWriter::FieldI64(int16_t id, int64_t v) {
  FieldHeader(id, TType::kI64);
  Varint(Zigzag(v));
}
void ThriftWriter::FieldBinary(int16_t id, const std::string& v) {
  FieldHeader(id, TType::kBinary);
  Binary(v);
}
void ThriftWriter::FieldStruct(int16_t id) {
  FieldHeader(id, TType::kStruct);
  BeginStruct();
}
void ThriftWriter::FieldList(int16_t id, TType elem, uint32_t count) {
  FieldHeader(id, TType::kList);
  if (count < 15) {
    out_.push_back(static_cast<char>((count << 4) | static_cast<uint32_t>(elem)));
  } else {
    out_.push_back(static_cast<char>(0xf0 | static_cast<int>(elem)));
    Varint(count);
  }
}
void ThriftWriter::I32(int32_t v) { Varint(Zigzag(v)); }
void ThriftWriter::I64(int64_t v) { Varint(Zigzag(v)); }
void ThriftWriter::Binary(const std::string& v) {
  Varint(v.size());
  out_.append(v);
}

}  // namespace d3p::interop::parquet::internal
