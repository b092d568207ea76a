// d3p::interop::parquet::internal: the thrift compact protocol (the encoding of parquet's
// footer and page headers), both ways. The decoder reads from a bounded byte range and throws
// std::runtime_error("thrift: ...") on anything that does not fit it: a read past the end, a
// varint longer than 10 bytes, an unknown field type, nesting deeper than kMaxDepth, a list
// longer than the bytes left could hold. Callers prefix the file name. No dependencies.
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace d3p::interop::parquet::internal {

// Compact protocol field and element types.
enum class TType : uint8_t {
  kStop = 0,
  kTrue = 1,
  kFalse = 2,
  kByte = 3,
  kI16 = 4,
  kI32 = 5,
  kI64 = 6,
  kDouble = 7,
  kBinary = 8,
  kList = 9,
  kSet = 10,
  kMap = 11,
  kStruct = 12,
};

class ThriftReader {
 public:
  static constexpr int kMaxDepth = 32;
  ThriftReader(const uint8_t* data, size_t size) : p_(data), end_(data + size), begin_(data) {}

  // Struct framing: BeginStruct before the first field of a struct, EndStruct after its stop.
  void BeginStruct();
  void EndStruct();
  // Reads the next field header. Returns false at the struct's stop field.
  bool NextField(int16_t* id, TType* type);
  // The value of a field of `type` (bool fields carry the value in the type).
  bool ReadBool(TType type);
  int64_t ReadVarInt(TType type);  // kByte, kI16, kI32, kI64, zigzag decoded
  int32_t ReadI32(TType type);     // as ReadVarInt, range-checked
  double ReadDouble();
  std::string ReadBinary();
  // List / set header: element type and count. Throws when the count exceeds the bytes left
  // (every element, bools included, takes at least one byte).
  void ReadListHeader(TType* elem, uint32_t* count);
  bool ReadListBool();  // a bool element of a list
  // Skips a value of `type` (recursing through structs, lists, maps up to kMaxDepth).
  void Skip(TType type);
  size_t consumed() const { return static_cast<size_t>(p_ - begin_); }

 private:
  uint8_t Byte();
  uint64_t Varint();
  void Expect(bool ok, const char* what) const;
  void SkipDepth(TType type, int depth);
  const uint8_t* p_;
  const uint8_t* end_;
  const uint8_t* begin_;
  std::vector<int16_t> last_id_;  // field id of the previous field, per open struct
};

class ThriftWriter {
 public:
  void BeginStruct();
  void EndStruct();  // writes the stop field
  void FieldBool(int16_t id, bool v);
  void FieldByte(int16_t id, int8_t v);
  void FieldI32(int16_t id, int32_t v);
  void FieldI64(int16_t id, int64_t v);
  void FieldBinary(int16_t id, const std::string& v);
  void FieldStruct(int16_t id);  // then the struct's fields, then EndStruct()
  void FieldList(int16_t id, TType elem, uint32_t count);  // then the elements
  // List elements.
  void I32(int32_t v);
  void I64(int64_t v);
  void Binary(const std::string& v);
  void ListStruct() { BeginStruct(); }  // a struct element: its fields, then EndStruct()
  const std::string& bytes() const { return out_; }
  std::string& bytes() { return out_; }

 private:
  void FieldHeader(int16_t id, TType type);
  void Varint(uint64_t v);
  std::string out_;
  std::vector<int16_t> last_id_;
};

}  // namespace d3p::interop::parquet::internal
