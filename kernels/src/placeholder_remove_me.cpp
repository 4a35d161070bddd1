// Lead's placeholder so the build configures before the kernels land; helper: delete this file.
namespace tbe::kernels {
int placeholder_remove_me() { return 0; }
}  // namespace tbe::kernels
