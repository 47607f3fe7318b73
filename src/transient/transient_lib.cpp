// Anchor translation unit of idisim_transient (keeps the library non-empty while modules are
// header-only).
namespace idisim::transient {
int LibraryAnchor() { return 0; }
}  // namespace idisim::transient
