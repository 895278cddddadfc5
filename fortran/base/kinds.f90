!> kinds: the numeric kinds used everywhere in tdek.
!! real(dp) is IEEE double precision; integer(i8) holds particle IDs and the
!! integer timeline of the block timestep scheme. real(sp), IEEE single precision, is the
!! storage of the SPH auxiliaries that are not integrated and carry far less accuracy
!! than 7 digits (grad-h factors, div v, |curl v|, alpha, v_sig: particle_fields.f90,
!! docs/decisions/memory.md); they are computed in real(dp).
module kinds
   use, intrinsic :: iso_fortran_env, only: real32, real64, int64, int32
   use, intrinsic :: iso_c_binding, only: c_bool
   implicit none
   private
   integer, parameter, public :: dp = real64
   integer, parameter, public :: sp = real32
   !> one-byte logicals: the per-particle flags (active, remove) and the kernels' masks
   integer, parameter, public :: flag_kind = c_bool
   integer, parameter, public :: i8 = int64
   integer, parameter, public :: i4 = int32
end module kinds
