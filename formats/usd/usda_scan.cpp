// The USDA layer walk: a recursive-descent parser over prims (bounded depth) that reads only the
// UsdGeomMesh attributes a cage needs and skips every other value as a balanced bracket run
// (an explicit stack, so no value nesting reaches the C++ stack).
#include "formats/usd/usda_scan.h"

#include <algorithm>

#include "formats/text/text_scan.h"
#include "formats/usd/usda_lexer.h"
#include "formats/usd/usda_values.h"

namespace cagemark::usd {

namespace {

enum class Want { Ints, Floats, Token, Points };

struct Context {
  std::string path;                  ///< "" for the layer root
  std::vector<std::string> arcs;     ///< composition arcs and variants above and on this prim
  std::vector<std::string> context;  ///< enclosing 'over' / 'class' prims
};

/// Why prims of this context are not this layer's alone: arcs first (they say what to flatten).
std::vector<std::string> reasons_of(const Context& c) {
  std::vector<std::string> r = c.arcs;
  r.insert(r.end(), c.context.begin(), c.context.end());
  if (r.size() > 3) r.resize(3);  // enough to tell a user what to flatten
  return r;
}

std::string child_path(const std::string& parent, const std::string& name) {
  if (!parent.empty() && parent.back() == '}') return parent + name;  // "/A{set=v}B"
  return parent + "/" + name;
}

void add_reason(std::vector<std::string>& list, const std::string& reason) {
  if (std::find(list.begin(), list.end(), reason) == list.end()) list.push_back(reason);
}

const char* arc_phrase(std::string_view key) {
  if (key == "references") return "a reference";
  if (key == "payload") return "a payload";
  if (key == "inherits") return "an inherits arc";
  if (key == "specializes") return "a specializes arc";
  if (key == "variantSets") return "variant set";  // its target is the quoted set name
  return nullptr;
}

/// An asset token's path: `@path@` or `@@@path@@@`.
std::string asset_text(std::string_view t) {
  const std::size_t q = t.size() >= 6 && t.substr(0, 3) == "@@@" ? 3
                        : t.size() >= 2 && t[0] == '@'           ? 1
                                                                 : 0;
  return std::string(t.substr(q, t.size() - 2 * q));
}

class Parser {
 public:
  Parser(const std::string& source, const std::string& label) : lx_(source, label) {}

  LayerScan run() {
    if (lx_.peek().is('(')) metadata("", nullptr);
    const Context root;
    while (lx_.peek().kind != TokKind::End) {
      const Tok& t = lx_.peek();
      if (t.is(';')) {
        lx_.next();
      } else if (t.is_word("def") || t.is_word("over") || t.is_word("class")) {
        prim(root, 1);
      } else {
        lx_.fail_at(t, "expected a prim ('def', 'over' or 'class') at the top level of the layer");
      }
    }
    return std::move(out_);
  }

 private:
  // ---- skipping -------------------------------------------------------------------------
  void collect(const Tok& t, std::vector<std::string>* refs) {
    if (assets_ && t.kind == TokKind::Asset && out_.asset_arcs.size() < kMaxAssetArcs)
      out_.asset_arcs.push_back(asset_text(t.text));
    if (!refs || refs->size() >= 16) return;
    if (t.kind == TokKind::Asset || t.kind == TokKind::Path || t.kind == TokKind::String)
      refs->emplace_back(t.text);
  }

  /// Skips one bracketed run starting at the next token ('[', '(' or '{').
  void skip_balanced(std::vector<std::string>* refs) {
    std::string open;
    std::vector<std::size_t> lines;
    do {
      const Tok t = lx_.next();
      if (t.kind == TokKind::End)
        lx_.fail(lines.back(), std::string("'") + open.back() + "' is never closed");
      if (t.is('[') || t.is('(') || t.is('{')) {
        if (open.size() >= kMaxBracketDepth)
          lx_.fail(t.line, "brackets nested deeper than " + std::to_string(kMaxBracketDepth) +
                               " levels; this is not a USD layer a pipeline writes");
        open += t.text[0];
        lines.push_back(t.line);
      } else if (t.is(']') || t.is(')') || t.is('}')) {
        if (open.empty()) lx_.fail_at(t, "unexpected closing bracket");
        const char want = open.back() == '[' ? ']' : open.back() == '(' ? ')' : '}';
        if (t.text[0] != want)
          lx_.fail_at(t, std::string("expected '") + want + "' to close the '" + open.back() +
                             "' opened on line " + std::to_string(lines.back()));
        open.pop_back();
        lines.pop_back();
      } else {
        collect(t, refs);
      }
    } while (!open.empty());
  }

  /// Skips one value: an atom, or a bracketed list / tuple / dictionary.
  void skip_value(std::vector<std::string>* refs) {
    const Tok& t = lx_.peek();
    if (t.is('[') || t.is('(') || t.is('{')) return skip_balanced(refs);
    if (t.kind == TokKind::Punct || t.kind == TokKind::End) lx_.fail_at(t, "expected a value");
    const Tok atom = lx_.next();
    collect(atom, refs);
    if (atom.kind == TokKind::Asset) {  // @layer@</prim> (offset = 1; scale = 2)
      if (lx_.peek().kind == TokKind::Path) collect(lx_.next(), refs);
      if (lx_.peek().is('(')) skip_balanced(nullptr);
    }
  }

  // ---- metadata ---------------------------------------------------------------------------
  /// `( key = value … )`; records composition arcs of the prim at `path` into `reasons`, and the
  /// layer's subLayers when path is empty.
  void metadata(const std::string& path, std::vector<std::string>* reasons) {
    lx_.expect('(', "'('");
    while (!lx_.accept(')')) {
      const Tok& t = lx_.peek();
      if (t.is(';') || t.kind == TokKind::String) {  // separators and doc strings
        lx_.next();
        continue;
      }
      if (t.kind != TokKind::Ident) lx_.fail_at(t, "expected a metadata name or ')'");
      Tok key = lx_.next();
      std::string_view op;
      if ((key.is_word("add") || key.is_word("append") || key.is_word("prepend") ||
           key.is_word("delete") || key.is_word("reorder")) &&
          lx_.peek().kind == TokKind::Ident) {
        op = key.text;
        key = lx_.next();
      }
      lx_.expect('=', "'=' after the metadata name");
      const bool none = lx_.peek().is_word("None");
      std::vector<std::string> refs;
      assets_ = op != "delete" &&
                (key.is_word("subLayers") || key.is_word("references") || key.is_word("payload"));
      skip_value(&refs);
      assets_ = false;
      if (path.empty() && key.is_word("subLayers")) {
        out_.sublayers.insert(out_.sublayers.end(), refs.begin(), refs.end());
      } else if (const char* phrase = arc_phrase(key.text);
                 phrase && reasons && !none && op != "delete") {
        std::string target;
        for (std::size_t i = 0; i < refs.size() && i < 3; ++i) target += (i ? ", " : "") + refs[i];
        if (refs.size() > 3) target += ", ...";
        out_.arcs.push_back(path + ": " + std::string(key.text) + " " + target);
        const std::string what = key.is_word("variantSets") ? std::string(phrase) + " " + target
                                 : target.empty()           ? std::string(phrase)
                                                  : std::string(phrase) + " (" + target + ")";
        add_reason(*reasons, "mesh geometry comes from " + what + " on " + path);
      }
    }
  }

  // ---- prims ------------------------------------------------------------------------------
  void prim(const Context& parent, std::size_t depth) {
    const Tok spec = lx_.next();
    if (depth > kMaxPrimDepth)
      lx_.fail(spec.line, "prims nested deeper than " + std::to_string(kMaxPrimDepth) + " levels");
    std::string_view type;
    if (lx_.peek().kind == TokKind::Ident) type = lx_.next().text;
    const Tok name = lx_.next();
    if (name.kind != TokKind::String) lx_.fail_at(name, "expected the prim's name in quotes");
    const std::string nm = unquote(name);
    if (!is_identifier(nm))
      lx_.fail(name.line, "prim name " + detail::quote(nm) + " is not a valid identifier");
    Context ctx;
    ctx.path = child_path(parent.path, nm);
    ctx.arcs = parent.arcs;
    ctx.context = parent.context;
    if (lx_.peek().is('(')) metadata(ctx.path, &ctx.arcs);
    if (spec.is_word("over"))
      add_reason(ctx.context, "mesh is in 'over' " + ctx.path +
                                  ", an override of a prim that another layer defines");
    if (spec.is_word("class"))
      add_reason(ctx.context, "mesh is in the class prim " + ctx.path +
                                  ", which is abstract (drawn only through prims that inherit or "
                                  "reference it)");
    ++out_.prims;
    long mesh = -1;
    if (type == "Mesh") {
      mesh = static_cast<long>(out_.meshes.size());
      RawMesh& m = out_.meshes.emplace_back();
      m.path = ctx.path;
      m.line = spec.line;
      m.specifier = spec.is_word("def")    ? Specifier::Def
                    : spec.is_word("over") ? Specifier::Over
                                           : Specifier::Class;
      m.hidden = reasons_of(ctx);
    }
    body(ctx, mesh, depth);
  }

  void body(const Context& ctx, long mesh, std::size_t depth) {
    const std::size_t open = lx_.expect('{', "'{' to open the prim's body").line;
    while (true) {
      const Tok& t = lx_.peek();
      if (t.is('}')) {
        lx_.next();
        return;
      }
      if (t.is(';')) {
        lx_.next();
        continue;
      }
      if (t.kind == TokKind::End)
        lx_.fail(open, "the '{' of " + ctx.path + " is never closed ('}' missing)");
      if (t.kind != TokKind::Ident)
        lx_.fail_at(t, "expected a prim, a property or '}' in " + ctx.path);
      if (t.is_word("def") || t.is_word("over") || t.is_word("class")) {
        prim(ctx, depth + 1);
      } else if (t.is_word("variantSet")) {
        variant_set(ctx, depth + 1);
      } else if (t.is_word("reorder")) {
        lx_.next();
        if (lx_.peek().is_word("nameChildren") || lx_.peek().is_word("properties")) {
          lx_.next();
          lx_.expect('=', "'=' after 'reorder'");
          skip_value(nullptr);
        } else {
          property(mesh);
        }
      } else {
        if (t.is_word("add") || t.is_word("append") || t.is_word("prepend") || t.is_word("delete"))
          lx_.next();
        property(mesh);
      }
    }
  }

  void variant_set(const Context& ctx, std::size_t depth) {
    const Tok kw = lx_.next();
    if (depth > kMaxPrimDepth)
      lx_.fail(kw.line,
               "variant sets nested deeper than " + std::to_string(kMaxPrimDepth) + " levels");
    const Tok set = lx_.next();
    if (set.kind != TokKind::String) lx_.fail_at(set, "expected the variant set's name in quotes");
    lx_.expect('=', "'=' after the variant set's name");
    lx_.expect('{', "'{' to open the variant set");
    while (!lx_.accept('}')) {
      const Tok v = lx_.next();
      if (v.kind != TokKind::String) lx_.fail_at(v, "expected a variant name in quotes or '}'");
      Context vctx;
      vctx.path = ctx.path + "{" + unquote(set) + "=" + unquote(v) + "}";
      vctx.arcs = ctx.arcs;
      vctx.context = ctx.context;
      add_reason(vctx.arcs, "mesh geometry comes from variant {" + unquote(set) + "=" + unquote(v) +
                                "} of " + ctx.path);
      if (lx_.peek().is('(')) metadata(ctx.path, &vctx.arcs);
      // Opinions inside a variant are not the prim's own: no attribute is recorded (mesh -1).
      body(vctx, -1, depth);
    }
  }

  // ---- properties -------------------------------------------------------------------------
  void property(long mesh) {
    if (lx_.peek().is_word("custom")) lx_.next();
    if (lx_.peek().is_word("uniform") || lx_.peek().is_word("config") ||
        lx_.peek().is_word("varying"))
      lx_.next();
    if (lx_.peek().is_word("rel")) {
      lx_.next();
      const Tok name = lx_.next();
      if (name.kind != TokKind::Ident) lx_.fail_at(name, "expected the relationship's name");
      if (lx_.accept('.')) lx_.next();
      if (lx_.accept('=')) skip_value(nullptr);
      if (lx_.peek().is('(')) skip_balanced(nullptr);
      return;
    }
    const Tok type = lx_.next();
    if (type.kind != TokKind::Ident)
      lx_.fail_at(type, "expected a property type such as 'float3[]'");
    bool array = false;
    if (lx_.accept('[')) {
      lx_.expect(']', "']' after '[' in an array type");
      array = true;
    }
    const Tok name = lx_.next();
    if (name.kind != TokKind::Ident)
      lx_.fail_at(name, "expected the name of the '" + std::string(type.text) + "' property");
    std::string_view suffix;
    if (lx_.accept('.')) {
      const Tok s = lx_.next();
      if (s.kind != TokKind::Ident)
        lx_.fail_at(s, "expected 'timeSamples', 'connect' or 'spline' after '.'");
      suffix = s.text;
    }
    if (lx_.accept('=')) {
      if (mesh >= 0 && (suffix.empty() || suffix == "timeSamples"))
        mesh_value(out_.meshes[static_cast<std::size_t>(mesh)], type, array, name, suffix);
      else
        skip_value(nullptr);
    }
    if (lx_.peek().is('(')) skip_balanced(nullptr);  // attribute metadata
  }

  /// The value of a Mesh property: recognised attributes are type-checked and read, the rest
  /// skipped.
  void mesh_value(RawMesh& m, const Tok& type, bool array, const Tok& name,
                  std::string_view suffix) {
    struct Entry {
      const char* name;
      Want want;
    };
    static const Entry table[] = {{"points", Want::Points},
                                  {"faceVertexCounts", Want::Ints},
                                  {"faceVertexIndices", Want::Ints},
                                  {"creaseIndices", Want::Ints},
                                  {"creaseLengths", Want::Ints},
                                  {"cornerIndices", Want::Ints},
                                  {"holeIndices", Want::Ints},
                                  {"creaseSharpnesses", Want::Floats},
                                  {"cornerSharpnesses", Want::Floats},
                                  {"subdivisionScheme", Want::Token},
                                  {"interpolateBoundary", Want::Token},
                                  {"triangleSubdivisionRule", Want::Token},
                                  {"orientation", Want::Token}};
    const Entry* e = nullptr;
    for (const Entry& x : table)
      if (name.text == x.name) e = &x;
    if (!e) return skip_value(nullptr);
    const std::string attr(name.text);
    const std::string t(type.text);
    const auto wrong_type = [&](const char* needed) {
      lx_.fail(name.line, "Mesh attribute '" + attr + "' of " + m.path + " is declared '" + t +
                              (array ? "[]" : "") + "'; UsdGeomMesh needs " + needed);
    };
    bool* present = nullptr;
    std::size_t* line = nullptr;
    switch (e->want) {
      case Want::Points: {
        if (!array || (t != "point3f" && t != "float3" && t != "point3d" && t != "double3"))
          wrong_type("'point3f[]'");
        m.points.type =
            (t == "point3f" || t == "float3") ? ScalarType::Float32 : ScalarType::Float64;
        present = &m.points.present;
        line = &m.points.line;
        if (suffix == "timeSamples") m.points.time_samples = true;
        break;
      }
      case Want::Ints: {
        if (!array || t != "int") wrong_type("'int[]'");
        RawInts& r = ints(m, attr);
        present = &r.present;
        line = &r.line;
        if (suffix == "timeSamples") r.time_samples = true;
        break;
      }
      case Want::Floats: {
        if (!array || (t != "float" && t != "double")) wrong_type("'float[]'");
        RawFloats& r = attr == "creaseSharpnesses" ? m.crease_sharpnesses : m.corner_sharpnesses;
        present = &r.present;
        line = &r.line;
        if (suffix == "timeSamples") r.time_samples = true;
        break;
      }
      case Want::Token: {
        if (array || t != "token") wrong_type("'token'");
        RawToken& r = token(m, attr);
        present = &r.present;
        line = &r.line;
        if (suffix == "timeSamples") r.time_samples = true;
        break;
      }
    }
    if (suffix == "timeSamples") {
      if (!*present) *line = name.line;  // for "only time-sampled (line n)"; a default overrides it
      return skip_value(nullptr);
    }
    if (lx_.peek().is_word("None")) return skip_value(nullptr);
    if (*present)
      lx_.fail(name.line, "attribute '" + attr + "' of " + m.path +
                              " is authored twice (first on line " + std::to_string(*line) + ")");
    *present = true;
    *line = name.line;
    switch (e->want) {
      case Want::Points:
        return read_point_list(lx_, m.points);
      case Want::Ints:
        return read_int_list(lx_, attr, ints(m, attr).values);
      case Want::Floats:
        return read_float_list(lx_, attr, t == "float",
                               attr == "creaseSharpnesses" ? m.crease_sharpnesses.values
                                                           : m.corner_sharpnesses.values);
      case Want::Token: {
        const Tok v = lx_.next();
        if (v.kind != TokKind::String)
          lx_.fail_at(v, "'" + attr + "' needs a quoted token such as \"catmullClark\"");
        token(m, attr).value = unquote(v);
        return;
      }
    }
  }

  static RawInts& ints(RawMesh& m, const std::string& a) {
    if (a == "faceVertexCounts") return m.face_vertex_counts;
    if (a == "faceVertexIndices") return m.face_vertex_indices;
    if (a == "creaseIndices") return m.crease_indices;
    if (a == "creaseLengths") return m.crease_lengths;
    if (a == "cornerIndices") return m.corner_indices;
    return m.hole_indices;
  }
  static RawToken& token(RawMesh& m, const std::string& a) {
    if (a == "subdivisionScheme") return m.subdivision_scheme;
    if (a == "interpolateBoundary") return m.interpolate_boundary;
    if (a == "triangleSubdivisionRule") return m.triangle_subdivision_rule;
    return m.orientation;
  }

  Lexer lx_;
  LayerScan out_;
  bool assets_ = false;  ///< inside the value of subLayers, references or payload
};

}  // namespace

LayerScan scan_layer(const std::string& source, const std::string& label) {
  return Parser(source, label).run();
}

const char* specifier_name(Specifier s) {
  switch (s) {
    case Specifier::Def:
      return "def";
    case Specifier::Over:
      return "over";
    case Specifier::Class:
      return "class";
  }
  return "?";
}

}  // namespace cagemark::usd
