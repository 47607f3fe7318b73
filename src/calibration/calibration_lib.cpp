// Anchor translation unit of idisim_calibration.
namespace idisim::calibration {
int LibraryAnchor() { return 0; }
}  // namespace idisim::calibration
