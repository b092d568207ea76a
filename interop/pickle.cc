// The pickle subset reader (see pickle.h). Opcode values follow Python's Lib/pickle.py
// documentation of the format (protocols 2-5).
#include "interop/pickle.h"

#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <unordered_map>
#include <unordered_set>

#include "base/base.h"

namespace d3p::interop::internal::pickle {

// Releases a value's children without recursion: a hand-made pickle may nest 300,000 lists (or
// a truncated one leave such a chain on the machine's stack), and the default member-wise
// destruction would recurse once per level and overflow the stack. Children this value owns
// alone are emptied first, so each destructor below runs on a value with no children left.
Value::~Value() {
  std::vector<ValuePtr> pending;
  auto take = [&pending](Value& v) {
    for (ValuePtr& x : v.items) pending.push_back(std::move(x));
    v.items.clear();
    for (auto& [k, x] : v.dict) {
      pending.push_back(std::move(k));
      pending.push_back(std::move(x));
    }
    v.dict.clear();
    for (auto& [n, x] : v.attrs) pending.push_back(std::move(x));
    v.attrs.clear();
  };
  take(*this);
  while (!pending.empty()) {
    ValuePtr p = std::move(pending.back());
    pending.pop_back();
    if (p && p.use_count() == 1) take(*p);
  }
}

namespace {

// The n-th child of a container (items, then dict keys and values, then attributes), or null.
const Value* Child(const Value& v, size_t n) {
  if (n < v.items.size()) return v.items[n].get();
  n -= v.items.size();
  if (n < 2 * v.dict.size()) return (n % 2 ? v.dict[n / 2].second : v.dict[n / 2].first).get();
  n -= 2 * v.dict.size();
  if (n < v.attrs.size()) return v.attrs[n].second.get();
  return nullptr;
}

// The nesting depth of `root` (a lone value is 1; a list holding it 2), walked without
// recursion; shared values are visited once and reference cycles (a list holding itself through
// the memo) are not followed. Returns kMaxDepth + 1 as soon as the depth exceeds kMaxDepth, and
// -1 for a value that contains itself.
int NestingDepth(const Value* root) {
  struct Frame {
    const Value* v;
    size_t next;
    int deepest;  // of the children finished so far
  };
  std::unordered_map<const Value*, int> done;
  std::unordered_set<const Value*> open;
  std::vector<Frame> path{{root, 0, 0}};
  open.insert(root);
  while (!path.empty()) {
    Frame& f = path.back();
    if (const Value* c = Child(*f.v, f.next++)) {
      if (open.count(c)) return -1;  // a reference cycle
      auto it = done.find(c);
      if (it != done.end()) {
        f.deepest = std::max(f.deepest, it->second);
        continue;
      }
      if (path.size() >= static_cast<size_t>(kMaxDepth)) return kMaxDepth + 1;
      open.insert(c);
      path.push_back({c, 0, 0});
      continue;
    }
    if (f.next <= f.v->items.size() + 2 * f.v->dict.size() + f.v->attrs.size()) continue;
    int d = f.deepest + 1;
    if (d > kMaxDepth) return kMaxDepth + 1;
    open.erase(f.v);
    done[f.v] = d;
    path.pop_back();
    if (!path.empty()) path.back().deepest = std::max(path.back().deepest, d);
  }
  return done[root];
}

// Every value the machine of this thread made (Load sets it): a pickle can build reference
// cycles (DUP + APPEND, or the memo), which shared_ptr never frees; when a load fails, Load
// empties every value still alive, which breaks them.
thread_local std::vector<std::weak_ptr<Value>>* g_made = nullptr;

ValuePtr Make(Kind k) {
  auto v = std::make_shared<Value>();
  v->kind = k;
  if (g_made) g_made->push_back(v);
  return v;
}
ValuePtr MakeInt(int64_t i) {
  auto v = Make(Kind::kInt);
  v->i = i;
  return v;
}
ValuePtr MakeStr(Kind k, std::string s) {
  auto v = Make(k);
  v->str = std::move(s);
  return v;
}

// Module names Python 3 writes under fix_imports (protocol 2) are mapped back to Python 3's.
std::string CanonicalGlobal(std::string module, const std::string& name) {
  if (module == "__builtin__") module = "builtins";
  if (module == "copy_reg") module = "copyreg";
  return module + "." + name;
}

bool IsNumpy(const std::string& g, const char* leaf) {
  return g == std::string("numpy.core.") + leaf || g == std::string("numpy._core.") + leaf;
}

// Parses a numpy dtype descriptor such as "f8", "<i4", "u1", "b1".
void ParseDescr(const std::string& descr, Array* a, const std::string& fail_prefix) {
  std::string d = descr;
  if (!d.empty() && (d[0] == '<' || d[0] == '>' || d[0] == '|' || d[0] == '=')) d = d.substr(1);
  if (d.size() < 2 || std::string("biuf").find(d[0]) == std::string::npos)
    throw std::runtime_error(fail_prefix + "numpy dtype '" + descr +
                             "' is not supported (only bool, int, uint and float arrays)");
  a->kind = d[0];
  a->item_size = 0;
  for (size_t k = 1; k < d.size(); ++k) {
    if (!std::isdigit(static_cast<unsigned char>(d[k])) || k > 3)
      throw std::runtime_error(fail_prefix + "numpy dtype '" + descr + "' is not supported");
    a->item_size = a->item_size * 10 + (d[k] - '0');
  }
  bool ok = a->kind == 'f' ? (a->item_size == 2 || a->item_size == 4 || a->item_size == 8)
                           : (a->item_size == 1 || a->item_size == 2 || a->item_size == 4 ||
                              a->item_size == 8);
  if (!ok) throw std::runtime_error(fail_prefix + "numpy dtype '" + descr + "' is not supported");
}

double HalfToDouble(uint16_t h) {
  int e = (h >> 10) & 0x1f, m = h & 0x3ff;
  double s = (h & 0x8000) ? -1 : 1;
  if (e == 0) return s * std::ldexp(m, -24);
  if (e == 31) return m ? std::nan("") : s * INFINITY;
  return s * std::ldexp(m + 1024, e - 25);
}

double ElementToDouble(const Array& a, const uint8_t* p) {
  switch (a.kind) {
    case 'b':
      return *p ? 1.0 : 0.0;
    case 'i': {
      if (a.item_size == 1) return static_cast<int8_t>(*p);
      if (a.item_size == 2) {
        int16_t x;
        std::memcpy(&x, p, 2);
        return x;
      }
      if (a.item_size == 4) {
        int32_t x;
        std::memcpy(&x, p, 4);
        return x;
      }
      int64_t x;
      std::memcpy(&x, p, 8);
      return static_cast<double>(x);
    }
    case 'u': {
      if (a.item_size == 1) return *p;
      if (a.item_size == 2) {
        uint16_t x;
        std::memcpy(&x, p, 2);
        return x;
      }
      if (a.item_size == 4) {
        uint32_t x;
        std::memcpy(&x, p, 4);
        return x;
      }
      uint64_t x;
      std::memcpy(&x, p, 8);
      return static_cast<double>(x);
    }
    default: {
      if (a.item_size == 2) {
        uint16_t x;
        std::memcpy(&x, p, 2);
        return HalfToDouble(x);
      }
      if (a.item_size == 4) {
        float x;
        std::memcpy(&x, p, 4);
        return x;
      }
      double x;
      std::memcpy(&x, p, 8);
      return x;
    }
  }
}

// Reorders Fortran-order data to C order.
std::vector<uint8_t> FortranToC(const std::vector<uint8_t>& f, const std::vector<int64_t>& shape,
                                int item) {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  std::vector<uint8_t> c(f.size());
  std::vector<int64_t> idx(shape.size(), 0);
  for (int64_t k = 0; k < n; ++k) {
    int64_t off = 0, stride = 1;
    for (size_t d = 0; d < shape.size(); ++d) {
      off += idx[d] * stride;
      stride *= shape[d];
    }
    std::memcpy(&c[k * item], &f[off * item], item);
    for (int d = static_cast<int>(shape.size()) - 1; d >= 0; --d) {
      if (++idx[d] < shape[d]) break;
      idx[d] = 0;
    }
  }
  return c;
}

class Machine {
 public:
  Machine(const std::vector<uint8_t>& b, std::string where) : b_(b), where_(std::move(where)) {}

  ValuePtr Run() {
    for (;;) {
      op_at_ = pos_;
      uint8_t op = U8();
      switch (op) {
        case 0x80: {  // PROTO
          int proto = U8();
          if (proto < 2 || proto > 5)
            Fail("pickle protocol " + std::to_string(proto) +
                 " is not supported (this reader handles protocols 2-5)");
          break;
        }
        case 0x95:
          Bytes(8);
          break;      // FRAME: framing is transparent here
        case 0x2e: {  // STOP
          if (stack_.size() != 1) Fail("STOP with " + std::to_string(stack_.size()) + " values");
          const int depth = NestingDepth(stack_.back().get());
          if (depth < 0)
            Fail(
                "a value contains itself (a reference cycle), which this reader does not "
                "support");
          if (depth > kMaxDepth)
            Fail("values are nested more than " + std::to_string(kMaxDepth) +
                 " levels deep (the reader's limit; Python's own pickler stops at its "
                 "recursion limit of 1000)");
          return stack_.back();
        }
        case 0x28:
          marks_.push_back(stack_.size());
          break;  // MARK
        case 0x30:
          Pop();
          break;  // POP
        case 0x31:
          PopMark();
          break;  // POP_MARK
        case 0x32:
          Push(Top());
          break;  // DUP
        case 0x4e:
          Push(Make(Kind::kNone));
          break;  // NONE
        case 0x88:
        case 0x89: {  // NEWTRUE, NEWFALSE
          auto v = Make(Kind::kBool);
          v->b = op == 0x88;
          Push(v);
          break;
        }
        case 0x4a:
          Push(MakeInt(static_cast<int32_t>(Le(4))));
          break;  // BININT
        case 0x4b:
          Push(MakeInt(U8()));
          break;  // BININT1
        case 0x4d:
          Push(MakeInt(static_cast<int64_t>(Le(2))));
          break;  // BININT2
        case 0x8a:
          Push(Long(U8()));
          break;  // LONG1
        case 0x8b:
          Push(Long(Len(4)));
          break;      // LONG4
        case 0x47: {  // BINFLOAT
          uint64_t bits = 0;
          for (int k = 0; k < 8; ++k) bits = (bits << 8) | U8();
          auto v = Make(Kind::kFloat);
          std::memcpy(&v->f, &bits, 8);
          Push(v);
          break;
        }
        case 0x8c:
          Push(MakeStr(Kind::kStr, Bytes(U8())));
          break;  // SHORT_BINUNICODE
        case 0x58:
          Push(MakeStr(Kind::kStr, Bytes(Len(4))));
          break;  // BINUNICODE
        case 0x8d:
          Push(MakeStr(Kind::kStr, Bytes(Len(8))));
          break;  // BINUNICODE8
        case 0x55:
          Push(MakeStr(Kind::kBytes, Bytes(U8())));
          break;  // SHORT_BINSTRING
        case 0x54:
          Push(MakeStr(Kind::kBytes, Bytes(Len(4))));
          break;  // BINSTRING
        case 0x43:
          Push(MakeStr(Kind::kBytes, Bytes(U8())));
          break;  // SHORT_BINBYTES
        case 0x42:
          Push(MakeStr(Kind::kBytes, Bytes(Len(4))));
          break;  // BINBYTES
        case 0x8e:
          Push(MakeStr(Kind::kBytes, Bytes(Len(8))));
          break;  // BINBYTES8
        case 0x96:
          Push(MakeStr(Kind::kBytes, Bytes(Len(8))));
          break;  // BYTEARRAY8
        case 0x29:
          Push(Make(Kind::kTuple));
          break;      // EMPTY_TUPLE
        case 0x74: {  // TUPLE
          auto v = Make(Kind::kTuple);
          v->items = PopMark();
          Push(v);
          break;
        }
        case 0x85:
        case 0x86:
        case 0x87: {  // TUPLE1..3
          size_t n = op - 0x84;
          if (stack_.size() < Floor() + n) Fail("TUPLE" + std::to_string(n) + " on a short stack");
          auto v = Make(Kind::kTuple);
          v->items.assign(stack_.end() - n, stack_.end());
          stack_.resize(stack_.size() - n);
          Push(v);
          break;
        }
        case 0x5d:
          Push(Make(Kind::kList));
          break;      // EMPTY_LIST
        case 0x6c: {  // LIST
          auto v = Make(Kind::kList);
          v->items = PopMark();
          Push(v);
          break;
        }
        case 0x61: {  // APPEND
          ValuePtr x = Pop();
          ListOf(Top(), "APPEND")->items.push_back(x);
          break;
        }
        case 0x65: {  // APPENDS
          std::vector<ValuePtr> xs = PopMark();
          Value* l = ListOf(Top(), "APPENDS");
          l->items.insert(l->items.end(), xs.begin(), xs.end());
          break;
        }
        case 0x7d:
          Push(Make(Kind::kDict));
          break;      // EMPTY_DICT
        case 0x64: {  // DICT
          std::vector<ValuePtr> xs = PopMark();
          auto d = Make(Kind::kDict);
          SetItems(d.get(), xs);
          Push(d);
          break;
        }
        case 0x73: {  // SETITEM
          ValuePtr val = Pop(), key = Pop();
          SetItems(DictOf(Top(), "SETITEM"), {key, val});
          break;
        }
        case 0x75: {  // SETITEMS
          std::vector<ValuePtr> xs = PopMark();
          SetItems(DictOf(Top(), "SETITEMS"), xs);
          break;
        }
        case 0x8f:
          Push(Make(Kind::kSet));
          break;      // EMPTY_SET
        case 0x90: {  // ADDITEMS
          std::vector<ValuePtr> xs = PopMark();
          if (Top()->kind != Kind::kSet) Fail("ADDITEMS on " + Describe(*Top()));
          Top()->items.insert(Top()->items.end(), xs.begin(), xs.end());
          break;
        }
        case 0x91: {  // FROZENSET
          auto v = Make(Kind::kSet);
          v->items = PopMark();
          Push(v);
          break;
        }
        case 0x94:
          memo_[static_cast<uint32_t>(memo_.size())] = Top();
          break;  // MEMOIZE
        case 0x71:
          memo_[U8()] = Top();
          break;  // BINPUT
        case 0x72:
          memo_[static_cast<uint32_t>(Le(4))] = Top();
          break;  // LONG_BINPUT
        case 0x68:
          Push(Memo(U8()));
          break;  // BINGET
        case 0x6a:
          Push(Memo(static_cast<uint32_t>(Le(4))));
          break;      // LONG_BINGET
        case 0x63: {  // GLOBAL
          std::string module = Line(), name = Line();
          Push(MakeStr(Kind::kGlobal, CanonicalGlobal(module, name)));
          break;
        }
        case 0x93: {  // STACK_GLOBAL
          ValuePtr name = Pop(), module = Pop();
          if (name->kind != Kind::kStr || module->kind != Kind::kStr)
            Fail("STACK_GLOBAL needs two str values");
          Push(MakeStr(Kind::kGlobal, CanonicalGlobal(module->str, name->str)));
          break;
        }
        case 0x52: {  // REDUCE
          ValuePtr args = Pop(), fn = Pop();
          Push(Reduce(*fn, *args));
          break;
        }
        case 0x81: {  // NEWOBJ
          ValuePtr args = Pop(), cls = Pop();
          Push(NewObject(*cls));
          break;
        }
        case 0x92: {  // NEWOBJ_EX
          ValuePtr kwargs = Pop(), args = Pop(), cls = Pop();
          Push(NewObject(*cls));
          break;
        }
        case 0x62: {  // BUILD
          ValuePtr state = Pop();
          Build(Top().get(), *state);
          break;
        }
        case 0x97:
        case 0x98:
          Fail(std::string(op == 0x97 ? "NEXT_BUFFER" : "READONLY_BUFFER") +
               " (out-of-band buffers) is not supported; pickle without buffer_callback");
        case 0x50:
        case 0x51:
          Fail("persistent ids (PERSID/BINPERSID) are not supported");
        case 0x82:
        case 0x83:
        case 0x84:
          Fail("extension codes (EXT1/2/4) are not supported");
        default: {
          char c = static_cast<char>(op);
          std::string name = (op >= 0x20 && op < 0x7f) ? std::string("'") + c + "'" : "";
          char hex[8];
          std::snprintf(hex, sizeof hex, "0x%02x", op);
          Fail("opcode " + std::string(hex) + (name.empty() ? "" : " " + name) +
               " is not supported (protocol 0/1 text opcodes or unknown; this reader handles "
               "protocols 2-5)");
        }
      }
    }
  }

 private:
  [[noreturn]] void Fail(const std::string& msg) const {
    throw std::runtime_error(where_ + ": pickle offset " + std::to_string(op_at_) + ": " + msg);
  }
  std::string Prefix() const { return where_ + ": pickle offset " + std::to_string(op_at_) + ": "; }

  uint8_t U8() {
    if (pos_ >= b_.size()) Fail("truncated (no STOP opcode)");
    return b_[pos_++];
  }
  uint64_t Le(int n) {
    uint64_t x = 0;
    for (int k = 0; k < n; ++k) x |= static_cast<uint64_t>(U8()) << (8 * k);
    return x;
  }
  size_t Len(int n) {
    uint64_t x = Le(n);
    if (x > b_.size() - pos_) Fail("length " + std::to_string(x) + " runs past the end");
    return static_cast<size_t>(x);
  }
  std::string Bytes(size_t n) {
    if (n > b_.size() - pos_) Fail("truncated (needs " + std::to_string(n) + " more bytes)");
    std::string s(reinterpret_cast<const char*>(b_.data() + pos_), n);
    pos_ += n;
    return s;
  }
  std::string Line() {
    std::string s;
    for (uint8_t c; (c = U8()) != '\n';) s.push_back(static_cast<char>(c));
    return s;
  }
  ValuePtr Long(size_t n) {
    std::string raw = Bytes(n);
    if (n <= 8) {
      uint64_t x = 0;
      for (size_t k = 0; k < n; ++k)
        x |= static_cast<uint64_t>(static_cast<uint8_t>(raw[k])) << (8 * k);
      if (n > 0 && n < 8 && (static_cast<uint8_t>(raw[n - 1]) & 0x80)) x |= ~uint64_t{0} << (8 * n);
      return MakeInt(static_cast<int64_t>(x));
    }
    return MakeStr(Kind::kBigInt, raw);
  }

  size_t Floor() const { return marks_.empty() ? 0 : marks_.back(); }
  void Push(ValuePtr v) { stack_.push_back(std::move(v)); }
  ValuePtr Pop() {
    if (stack_.size() <= Floor()) Fail("stack underflow");
    ValuePtr v = stack_.back();
    stack_.pop_back();
    return v;
  }
  const ValuePtr& Top() {
    if (stack_.size() <= Floor()) Fail("stack underflow");
    return stack_.back();
  }
  std::vector<ValuePtr> PopMark() {
    if (marks_.empty()) Fail("no MARK on the stack");
    size_t m = marks_.back();
    marks_.pop_back();
    std::vector<ValuePtr> xs(stack_.begin() + m, stack_.end());
    stack_.resize(m);
    return xs;
  }
  ValuePtr Memo(uint32_t k) {
    auto it = memo_.find(k);
    if (it == memo_.end()) Fail("memo key " + std::to_string(k) + " was never stored");
    return it->second;
  }
  Value* ListOf(const ValuePtr& v, const char* op) {
    if (v->kind != Kind::kList) Fail(std::string(op) + " on " + Describe(*v));
    return v.get();
  }
  Value* DictOf(const ValuePtr& v, const char* op) {
    if (v->kind != Kind::kDict) Fail(std::string(op) + " on " + Describe(*v));
    return v.get();
  }
  void SetItems(Value* d, const std::vector<ValuePtr>& xs) {
    if (xs.size() % 2) Fail("odd number of dict items");
    for (size_t k = 0; k < xs.size(); k += 2) {
      bool replaced = false;
      if (xs[k]->kind == Kind::kStr)
        for (auto& kv : d->dict)
          if (kv.first->kind == Kind::kStr && kv.first->str == xs[k]->str) {
            kv.second = xs[k + 1];
            replaced = true;
          }
      if (!replaced) d->dict.emplace_back(xs[k], xs[k + 1]);
    }
  }

  const Value& Arg(const Value& args, size_t k, const std::string& fn) {
    if (args.kind != Kind::kTuple || args.items.size() <= k)
      Fail(fn + " called with " + std::to_string(args.items.size()) + " arguments");
    return *args.items[k];
  }
  ValuePtr NewObject(const Value& cls) {
    if (cls.kind != Kind::kGlobal) Fail("NEWOBJ of " + Describe(cls) + ", not a class");
    auto o = MakeStr(Kind::kObject, cls.str);
    return o;
  }
  ValuePtr DtypeOf(const Value& v, const std::string& fn) {
    if (v.kind != Kind::kDtype) Fail(fn + ": expected a numpy dtype, got " + Describe(v));
    return std::make_shared<Value>(v);
  }

  ValuePtr Reduce(const Value& fn, const Value& args) {
    if (fn.kind != Kind::kGlobal) Fail("REDUCE on " + Describe(fn) + ", not a callable");
    const std::string& g = fn.str;
    if (args.kind != Kind::kTuple) Fail(g + " called with " + Describe(args) + ", not a tuple");
    if (IsNumpy(g, "multiarray._reconstruct")) {
      auto v = Make(Kind::kArray);
      v->array = std::make_shared<Array>();
      v->pending = g;
      return v;
    }
    if (g == "numpy.dtype") {
      const Value& d = Arg(args, 0, g);
      if (d.kind != Kind::kStr) Fail("numpy.dtype of " + Describe(d));
      auto v = Make(Kind::kDtype);
      v->array = std::make_shared<Array>();
      ParseDescr(d.str, v->array.get(), Prefix());
      v->pending = "<";  // byte order until BUILD says otherwise
      if (d.str[0] == '>') v->pending = ">";
      return v;
    }
    if (IsNumpy(g, "multiarray.scalar")) {
      const Value& dt = Arg(args, 0, g);
      ValuePtr d = DtypeOf(dt, g);
      const Value& raw = Arg(args, 1, g);
      if (raw.kind != Kind::kBytes) Fail(g + ": data is " + Describe(raw) + ", not bytes");
      Array a = *d->array;
      if (raw.str.size() != static_cast<size_t>(a.item_size))
        Fail(g + ": " + std::to_string(raw.str.size()) + " data bytes for a " +
             std::to_string(a.item_size) + "-byte scalar");
      std::vector<uint8_t> bytes(raw.str.begin(), raw.str.end());
      if (d->pending == ">") std::reverse(bytes.begin(), bytes.end());
      double x = ElementToDouble(a, bytes.data());
      if (a.kind == 'f') {
        auto v = Make(Kind::kFloat);
        v->f = x;
        return v;
      }
      if (a.kind == 'b') {
        auto v = Make(Kind::kBool);
        v->b = x != 0;
        return v;
      }
      int64_t iv = static_cast<int64_t>(x);
      if (a.item_size == 8) std::memcpy(&iv, bytes.data(), 8);  // exact for 64-bit ints
      return MakeInt(iv);
    }
    if (IsNumpy(g, "numeric._frombuffer")) {
      const Value& buf = Arg(args, 0, g);
      if (buf.kind != Kind::kBytes) Fail(g + ": buffer is " + Describe(buf));
      ValuePtr d = DtypeOf(Arg(args, 1, g), g);
      const Value& shape = Arg(args, 2, g);
      const Value& order = Arg(args, 3, g);
      auto v = Make(Kind::kArray);
      v->array = std::make_shared<Array>(*d->array);
      FinishArray(v->array.get(), shape, d->pending == ">",
                  order.kind == Kind::kStr && order.str == "F", buf.str, g);
      return v;
    }
    if (g == "_codecs.encode") {
      const Value& s = Arg(args, 0, g);
      if (s.kind != Kind::kStr) Fail(g + " of " + Describe(s));
      return MakeStr(Kind::kBytes, Latin1(s.str));
    }
    if (g == "builtins.bytes" || g == "builtins.bytearray") {
      if (args.items.empty()) return MakeStr(Kind::kBytes, "");
      const Value& a = *args.items[0];
      if (a.kind == Kind::kBytes) return MakeStr(Kind::kBytes, a.str);
      if (a.kind == Kind::kStr && args.items.size() >= 2)
        return MakeStr(Kind::kBytes, Latin1(a.str));
      if (a.kind == Kind::kList) {
        std::string s;
        for (const auto& x : a.items) s.push_back(static_cast<char>(x->i));
        return MakeStr(Kind::kBytes, s);
      }
      Fail(g + " of " + Describe(a));
    }
    if (g == "builtins.set" || g == "builtins.frozenset") {
      auto v = Make(Kind::kSet);
      if (!args.items.empty()) v->items = args.items[0]->items;
      return v;
    }
    if (g == "collections.OrderedDict") return Make(Kind::kDict);
    if (g == "copyreg._reconstructor") return NewObject(Arg(args, 0, g));
    Fail("callable " + g +
         " is not supported (only numpy arrays/dtypes/scalars, bytes, sets "
         "and plain objects can be read)");
  }

  std::string Latin1(const std::string& utf8) {
    std::string out;
    for (size_t k = 0; k < utf8.size();) {
      uint8_t c = static_cast<uint8_t>(utf8[k]);
      if (c < 0x80) {
        out.push_back(static_cast<char>(c));
        ++k;
      } else if ((c & 0xe0) == 0xc0 && k + 1 < utf8.size()) {
        uint32_t cp = ((c & 0x1f) << 6) | (static_cast<uint8_t>(utf8[k + 1]) & 0x3f);
        if (cp > 0xff)
          Fail("_codecs.encode: character U+" + std::to_string(cp) + " is not latin-1");
        out.push_back(static_cast<char>(cp));
        k += 2;
      } else {
        Fail("_codecs.encode: text is not latin-1");
      }
    }
    return out;
  }

  void FinishArray(Array* a, const Value& shape, bool big_endian, bool fortran,
                   const std::string& raw, const std::string& fn) {
    if (shape.kind != Kind::kTuple) Fail(fn + ": shape is " + Describe(shape));
    a->shape.clear();
    int64_t n = 1;
    for (const auto& s : shape.items) {
      if (s->kind != Kind::kInt || s->i < 0) Fail(fn + ": bad shape entry " + Describe(*s));
      if (s->i > 0 && n > (int64_t{1} << 40) / s->i) Fail(fn + ": array shape is too large");
      a->shape.push_back(s->i);
      n *= s->i;
    }
    if (static_cast<int64_t>(raw.size()) != n * a->item_size)
      Fail(fn + ": " + std::to_string(raw.size()) + " data bytes for " + std::to_string(n) +
           " elements of " + std::to_string(a->item_size) + " bytes");
    a->data.assign(raw.begin(), raw.end());
    if (big_endian && a->item_size > 1)
      for (int64_t k = 0; k < n; ++k)
        std::reverse(a->data.begin() + k * a->item_size, a->data.begin() + (k + 1) * a->item_size);
    if (fortran && a->shape.size() > 1) a->data = FortranToC(a->data, a->shape, a->item_size);
  }

  void Build(Value* obj, const Value& state) {
    if (obj->kind == Kind::kDtype) {
      // (version, byteorder, subarray, names, fields, elsize, alignment, flags[, metadata])
      if (state.kind != Kind::kTuple || state.items.size() < 5)
        Fail("numpy.dtype state is " + Describe(state));
      const Value& order = *state.items[1];
      if (order.kind == Kind::kStr && !order.str.empty()) obj->pending = order.str;
      if (state.items[2]->kind != Kind::kNone || state.items[3]->kind != Kind::kNone)
        Fail("structured or sub-array numpy dtypes are not supported");
      return;
    }
    if (obj->kind == Kind::kArray) {
      if (obj->pending.empty()) Fail("BUILD on an array that is already complete");
      // (version, shape, dtype, is_fortran, rawdata)
      if (state.kind != Kind::kTuple || state.items.size() != 5)
        Fail("ndarray state is " + Describe(state));
      const Value& dt = *state.items[2];
      if (dt.kind != Kind::kDtype) Fail("ndarray state dtype is " + Describe(dt));
      const Value& raw = *state.items[4];
      if (raw.kind != Kind::kBytes)
        Fail("ndarray data is " + Describe(raw) + " (object arrays are not supported)");
      *obj->array = *dt.array;
      bool fortran =
          state.items[3]->kind == Kind::kBool ? state.items[3]->b : state.items[3]->i != 0;
      FinishArray(obj->array.get(), *state.items[1], dt.pending == ">", fortran, raw.str,
                  obj->pending);
      obj->pending.clear();
      return;
    }
    if (obj->kind != Kind::kObject) Fail("BUILD on " + Describe(*obj));
    auto add = [&](const Value& d) {
      if (d.kind == Kind::kNone) return;
      if (d.kind != Kind::kDict)
        Fail("state of " + obj->str + " is " + Describe(d) + ", not a dict");
      for (const auto& [k, v] : d.dict) {
        if (k->kind != Kind::kStr) Fail("attribute name of " + obj->str + " is " + Describe(*k));
        bool replaced = false;
        for (auto& a : obj->attrs)
          if (a.first == k->str) {
            a.second = v;
            replaced = true;
          }
        if (!replaced) obj->attrs.emplace_back(k->str, v);
      }
    };
    if (state.kind == Kind::kTuple && state.items.size() == 2) {
      add(*state.items[0]);
      add(*state.items[1]);
    } else {
      add(state);
    }
  }

  const std::vector<uint8_t>& b_;
  std::string where_;
  size_t pos_ = 0, op_at_ = 0;
  std::vector<ValuePtr> stack_;
  std::vector<size_t> marks_;
  std::unordered_map<uint32_t, ValuePtr> memo_;
};

}  // namespace

int64_t Array::size() const {
  int64_t n = 1;
  for (int64_t s : shape) n *= s;
  return n;
}

std::vector<double> Array::ToDoubles() const {
  std::vector<double> out(static_cast<size_t>(size()));
  for (size_t k = 0; k < out.size(); ++k) out[k] = ElementToDouble(*this, &data[k * item_size]);
  return out;
}

ValuePtr Load(const std::vector<uint8_t>& bytes, const std::string& where) {
  std::vector<std::weak_ptr<Value>> made;
  struct Registry {
    std::vector<std::weak_ptr<Value>>* prev;
    explicit Registry(std::vector<std::weak_ptr<Value>>* m) : prev(g_made) { g_made = m; }
    ~Registry() { g_made = prev; }
  } registry(&made);
  // After a failure (the machine is gone): what is still alive is held by a cycle; empty it.
  auto break_cycles = [&made] {
    g_made = nullptr;
    for (const std::weak_ptr<Value>& w : made)
      if (ValuePtr v = w.lock()) {
        std::vector<ValuePtr> items = std::move(v->items);
        auto dict = std::move(v->dict);
        auto attrs = std::move(v->attrs);
        v->items.clear();
        v->dict.clear();
        v->attrs.clear();
      }
  };
  try {
    return Machine(bytes, where).Run();
  } catch (const std::logic_error& e) {  // a bound our checks missed: still the input's fault
    break_cycles();
    throw std::runtime_error(where + ": malformed pickle (" + e.what() + ")");
  } catch (...) {
    break_cycles();
    throw;
  }
}

ValuePtr LoadFile(const std::string& path) {
  struct stat st;  // a missing file says "cannot open"; ReadFile refuses a FIFO
  if (::stat(path.c_str(), &st) != 0) throw std::runtime_error(path + ": cannot open");
  const std::string text = base::ReadFile(path);
  return Load(std::vector<uint8_t>(text.begin(), text.end()), path);
}

std::string Describe(const Value& v) {
  switch (v.kind) {
    case Kind::kNone:
      return "None";
    case Kind::kBool:
      return "bool";
    case Kind::kInt:
    case Kind::kBigInt:
      return "int";
    case Kind::kFloat:
      return "float";
    case Kind::kStr:
      return "str";
    case Kind::kBytes:
      return "bytes";
    case Kind::kTuple:
      return "tuple";
    case Kind::kList:
      return "list";
    case Kind::kDict:
      return "dict";
    case Kind::kSet:
      return "set";
    case Kind::kGlobal:
      return "global " + v.str;
    case Kind::kObject:
      return "object " + v.str;
    case Kind::kArray:
      return "numpy array";
    case Kind::kDtype:
      return "numpy dtype";
    case Kind::kMark:
      return "mark";
  }
  return "?";
}

const Value* Attr(const Value& o, const std::string& name) {
  if (o.kind != Kind::kObject) return nullptr;
  for (const auto& [k, v] : o.attrs)
    if (k == name) return v.get();
  return nullptr;
}

const Value* Item(const Value& d, const std::string& key) {
  if (d.kind != Kind::kDict) return nullptr;
  for (const auto& [k, v] : d.dict)
    if (k->kind == Kind::kStr && k->str == key) return v.get();
  return nullptr;
}

double AsDouble(const Value& v, const std::string& what) {
  switch (v.kind) {
    case Kind::kBool:
      return v.b ? 1 : 0;
    case Kind::kInt:
      return static_cast<double>(v.i);
    case Kind::kFloat:
      return v.f;
    case Kind::kArray:
      if (v.array->size() == 1) return v.array->ToDoubles()[0];
      break;
    default:
      break;
  }
  throw std::runtime_error(what + " is " + Describe(v) + ", not a number");
}

std::vector<double> AsDoubles(const Value& v, const std::string& what) {
  if (v.kind == Kind::kArray) return v.array->ToDoubles();
  if (v.kind == Kind::kList || v.kind == Kind::kTuple) {
    std::vector<double> out;
    for (const auto& x : v.items) out.push_back(AsDouble(*x, what));
    return out;
  }
  if (v.kind == Kind::kBool || v.kind == Kind::kInt || v.kind == Kind::kFloat)
    return {AsDouble(v, what)};
  throw std::runtime_error(what + " is " + Describe(v) + ", not an array of numbers");
}

}  // namespace d3p::interop::internal::pickle
