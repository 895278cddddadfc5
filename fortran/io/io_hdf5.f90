!> io_hdf5: thin helpers over the HDF5 Fortran API for what tdek writes and reads:
!! scalar/array attributes, string attributes, 1-D and 2-D datasets (with 'Units' and
!! 'Description' attributes). Errors are returned in ierr; nothing stops.
module io_hdf5
   use hdf5
   use kinds, only: dp, sp, i8
   implicit none
   private

   public :: hid_t, hsize_t
   public :: h5_start, h5_create, h5_open_read, h5_open_rw, h5_close, h5_group_create, h5_group_open, h5_group_close
   public :: h5_attr_write, h5_attr_write_string, h5_attr_read, h5_attr_read_string
   public :: h5_dset_write, h5_dset_read, h5_dset_exists, h5_dset_rows, h5_link_exists, h5_dset_shape, h5_attr_exists

   interface h5_attr_write
      module procedure attr_write_real, attr_write_real_array, attr_write_int, attr_write_int_array, &
         attr_write_int8_array
   end interface h5_attr_write

   interface h5_attr_read
      module procedure attr_read_real, attr_read_int, attr_read_int8_array
   end interface h5_attr_read

   interface h5_dset_write
      module procedure dset_write_real1, dset_write_real1_sp, dset_write_real2, dset_write_int8, dset_write_int4
   end interface h5_dset_write

   interface h5_dset_read
      module procedure dset_read_real1, dset_read_real1_sp, dset_read_real2, dset_read_int8, dset_read_int4
   end interface h5_dset_read

   logical :: started = .false.

contains

   subroutine h5_start(ierr)
      integer, intent(out) :: ierr
      ierr = 0
      if (started) return
      call h5open_f(ierr)
      if (ierr == 0) call h5eset_auto_f(0, ierr)   ! errors are reported through ierr
      started = (ierr == 0)
   end subroutine h5_start

   subroutine h5_create(path, file_id, ierr)
      character(len=*), intent(in) :: path
      integer(hid_t), intent(out) :: file_id
      integer, intent(out) :: ierr
      call h5_start(ierr)
      if (ierr == 0) call h5fcreate_f(path, H5F_ACC_TRUNC_F, file_id, ierr)
   end subroutine h5_create

   subroutine h5_open_read(path, file_id, ierr)
      character(len=*), intent(in) :: path
      integer(hid_t), intent(out) :: file_id
      integer, intent(out) :: ierr
      call h5_start(ierr)
      if (ierr == 0) call h5fopen_f(path, H5F_ACC_RDONLY_F, file_id, ierr)
   end subroutine h5_open_read

   subroutine h5_open_rw(path, file_id, ierr)
      character(len=*), intent(in) :: path
      integer(hid_t), intent(out) :: file_id
      integer, intent(out) :: ierr
      call h5_start(ierr)
      if (ierr == 0) call h5fopen_f(path, H5F_ACC_RDWR_F, file_id, ierr)
   end subroutine h5_open_rw

   subroutine h5_close(file_id, ierr)
      integer(hid_t), intent(in) :: file_id
      integer, intent(out) :: ierr
      call h5fclose_f(file_id, ierr)
   end subroutine h5_close

   subroutine h5_group_create(loc, name, group_id, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer(hid_t), intent(out) :: group_id
      integer, intent(out) :: ierr
      call h5gcreate_f(loc, name, group_id, ierr)
   end subroutine h5_group_create

   subroutine h5_group_open(loc, name, group_id, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer(hid_t), intent(out) :: group_id
      integer, intent(out) :: ierr
      call h5gopen_f(loc, name, group_id, ierr)
   end subroutine h5_group_open

   subroutine h5_group_close(group_id, ierr)
      integer(hid_t), intent(in) :: group_id
      integer, intent(out) :: ierr
      call h5gclose_f(group_id, ierr)
   end subroutine h5_group_close

   logical function h5_link_exists(loc, name)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer :: ierr
      call h5lexists_f(loc, name, h5_link_exists, ierr)
      if (ierr /= 0) h5_link_exists = .false.
   end function h5_link_exists

   logical function h5_dset_exists(loc, name)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      h5_dset_exists = h5_link_exists(loc, name)
   end function h5_dset_exists

   !> whether loc has the attribute name (a failed query counts as absent)
   logical function h5_attr_exists(loc, name)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer :: ierr
      call h5aexists_f(loc, name, h5_attr_exists, ierr)
      if (ierr /= 0) h5_attr_exists = .false.
   end function h5_attr_exists

   ! ---------------------------------------------------------------- attributes

   subroutine attr_write_real(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(dp), intent(in) :: value
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr
      integer(hsize_t) :: dims(1)
      dims(1) = 1
      call h5screate_f(H5S_SCALAR_F, space, ierr)
      if (ierr /= 0) return
      call h5acreate_f(loc, name, H5T_NATIVE_DOUBLE, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, H5T_NATIVE_DOUBLE, value, dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
   end subroutine attr_write_real

   subroutine attr_write_real_array(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(dp), intent(in) :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5acreate_f(loc, name, H5T_NATIVE_DOUBLE, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, H5T_NATIVE_DOUBLE, values, dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
   end subroutine attr_write_real_array

   subroutine attr_write_int(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(in) :: value
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr
      integer(hsize_t) :: dims(1)
      dims(1) = 1
      call h5screate_f(H5S_SCALAR_F, space, ierr)
      if (ierr /= 0) return
      call h5acreate_f(loc, name, H5T_NATIVE_INTEGER, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, H5T_NATIVE_INTEGER, value, dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
   end subroutine attr_write_int

   subroutine attr_write_int_array(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(in) :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5acreate_f(loc, name, H5T_NATIVE_INTEGER, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, H5T_NATIVE_INTEGER, values, dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
   end subroutine attr_write_int_array

   subroutine attr_write_int8_array(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer(i8), intent(in), target :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr, dtype
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      dtype = h5kind_to_type(i8, H5_INTEGER_KIND)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5acreate_f(loc, name, dtype, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, dtype, values, dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
   end subroutine attr_write_int8_array

   subroutine h5_attr_write_string(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, value
      integer, intent(out) :: ierr
      integer(hid_t) :: space, attr, dtype
      integer(hsize_t) :: dims(1)
      dims(1) = 1
      call h5tcopy_f(H5T_FORTRAN_S1, dtype, ierr)
      if (ierr /= 0) return
      call h5tset_size_f(dtype, int(max(len_trim(value), 1), kind=8), ierr)
      call h5screate_f(H5S_SCALAR_F, space, ierr)
      call h5acreate_f(loc, name, dtype, space, attr, ierr)
      if (ierr == 0) call h5awrite_f(attr, dtype, trim(value), dims, ierr)
      if (ierr == 0) call h5aclose_f(attr, ierr)
      call h5sclose_f(space, ierr)
      call h5tclose_f(dtype, ierr)
   end subroutine h5_attr_write_string

   subroutine attr_read_real(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(dp), intent(out) :: value
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: attr
      integer(hsize_t) :: dims(1)
      real(dp) :: buf(1)
      dims(1) = 1
      value = 0.0_dp
      call h5aopen_f(loc, name, attr, ierr)
      if (ierr /= 0) return
      call h5aread_f(attr, H5T_NATIVE_DOUBLE, buf, dims, ierr)
      value = buf(1)
      call h5aclose_f(attr, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine attr_read_real

   subroutine attr_read_int(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(out) :: value
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: attr
      integer(hsize_t) :: dims(1)
      integer :: buf(1)
      dims(1) = 1
      value = 0
      call h5aopen_f(loc, name, attr, ierr)
      if (ierr /= 0) return
      call h5aread_f(attr, H5T_NATIVE_INTEGER, buf, dims, ierr)
      value = buf(1)
      call h5aclose_f(attr, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine attr_read_int

   subroutine attr_read_int8_array(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer(i8), intent(out), target :: values(:)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: attr, dtype
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      dtype = h5kind_to_type(i8, H5_INTEGER_KIND)
      values = 0
      call h5aopen_f(loc, name, attr, ierr)
      if (ierr /= 0) return
      call h5aread_f(attr, dtype, values, dims, ierr)
      call h5aclose_f(attr, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine attr_read_int8_array

   subroutine h5_attr_read_string(loc, name, value, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      character(len=*), intent(out) :: value
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: attr, dtype, mtype
      integer(hsize_t) :: dims(1)
      integer(size_t) :: length
      dims(1) = 1
      value = ''
      call h5aopen_f(loc, name, attr, ierr)
      if (ierr /= 0) return
      call h5aget_type_f(attr, dtype, ierr)
      call h5tget_size_f(dtype, length, ierr)
      call h5tcopy_f(H5T_FORTRAN_S1, mtype, ierr)
      call h5tset_size_f(mtype, int(len(value), size_t), ierr)
      call h5aread_f(attr, mtype, value, dims, ierr)
      if (length < len(value)) value(length + 1:) = ''
      call h5tclose_f(mtype, ierr)
      call h5tclose_f(dtype, ierr)
      call h5aclose_f(attr, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine h5_attr_read_string

   ! ---------------------------------------------------------------- datasets

   subroutine describe(dset, units, description, ierr)
      integer(hid_t), intent(in) :: dset
      character(len=*), intent(in) :: units, description
      integer, intent(inout) :: ierr
      integer :: status
      if (ierr /= 0) return
      call h5_attr_write_string(dset, 'Units', units, status)
      call h5_attr_write_string(dset, 'Description', description, ierr)
      if (status /= 0) ierr = status
   end subroutine describe

   subroutine dset_write_real1(loc, name, values, units, description, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, units, description
      real(dp), intent(in) :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5dcreate_f(loc, name, H5T_NATIVE_DOUBLE, space, dset, ierr)
      if (ierr == 0) call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, dims, ierr)
      call describe(dset, units, description, ierr)
      call h5dclose_f(dset, ierr)
      call h5sclose_f(space, ierr)
   end subroutine dset_write_real1

   !> single precision (kinds.f90 sp), stored as 32-bit floats
   subroutine dset_write_real1_sp(loc, name, values, units, description, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, units, description
      real(sp), intent(in) :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5dcreate_f(loc, name, H5T_NATIVE_REAL, space, dset, ierr)
      if (ierr == 0) call h5dwrite_f(dset, H5T_NATIVE_REAL, values, dims, ierr)
      call describe(dset, units, description, ierr)
      call h5dclose_f(dset, ierr)
      call h5sclose_f(space, ierr)
   end subroutine dset_write_real1_sp

   !> a Fortran (k, n) array appears as (n, k) rows in C order: one row per particle
   subroutine dset_write_real2(loc, name, values, units, description, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, units, description
      real(dp), intent(in) :: values(:, :)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, dset
      integer(hsize_t) :: dims(2)
      dims = shape(values, kind=hsize_t)
      call h5screate_simple_f(2, dims, space, ierr)
      if (ierr /= 0) return
      call h5dcreate_f(loc, name, H5T_NATIVE_DOUBLE, space, dset, ierr)
      if (ierr == 0) call h5dwrite_f(dset, H5T_NATIVE_DOUBLE, values, dims, ierr)
      call describe(dset, units, description, ierr)
      call h5dclose_f(dset, ierr)
      call h5sclose_f(space, ierr)
   end subroutine dset_write_real2

   subroutine dset_write_int8(loc, name, values, units, description, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, units, description
      integer(i8), intent(in), target :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, dset, dtype
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      dtype = h5kind_to_type(i8, H5_INTEGER_KIND)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5dcreate_f(loc, name, dtype, space, dset, ierr)
      if (ierr == 0) call h5dwrite_f(dset, dtype, values, dims, ierr)
      call describe(dset, units, description, ierr)
      call h5dclose_f(dset, ierr)
      call h5sclose_f(space, ierr)
   end subroutine dset_write_int8

   subroutine dset_write_int4(loc, name, values, units, description, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name, units, description
      integer, intent(in) :: values(:)
      integer, intent(out) :: ierr
      integer(hid_t) :: space, dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5screate_simple_f(1, dims, space, ierr)
      if (ierr /= 0) return
      call h5dcreate_f(loc, name, H5T_NATIVE_INTEGER, space, dset, ierr)
      if (ierr == 0) call h5dwrite_f(dset, H5T_NATIVE_INTEGER, values, dims, ierr)
      call describe(dset, units, description, ierr)
      call h5dclose_f(dset, ierr)
      call h5sclose_f(space, ierr)
   end subroutine dset_write_int4

   !> number of rows (particles) of a dataset: its slowest-varying (last Fortran) dimension
   !> rank, dims (in the Fortran order: a (N,3) numpy array is dims = (3, N)) and whether
   !! a dataset holds integers; ierr /= 0 when it cannot be opened
   subroutine h5_dset_shape(loc, name, rank, dims, is_integer, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(out) :: rank
      integer(hsize_t), intent(out) :: dims(2)
      logical, intent(out) :: is_integer
      integer, intent(out) :: ierr
      integer(hid_t) :: dset, space, dtype
      integer(hsize_t) :: maxdims(2)
      integer :: type_class, status
      rank = 0
      dims = 0
      is_integer = .false.
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dget_space_f(dset, space, ierr)
      if (ierr == 0) call h5sget_simple_extent_ndims_f(space, rank, ierr)
      if (ierr == 0 .and. rank >= 1 .and. rank <= 2) then
         call h5sget_simple_extent_dims_f(space, dims(1:rank), maxdims(1:rank), status)
         if (status < 0) ierr = status
      end if
      call h5sclose_f(space, status)
      call h5dget_type_f(dset, dtype, status)
      if (status == 0) then
         call h5tget_class_f(dtype, type_class, status)
         is_integer = type_class == H5T_INTEGER_F
         call h5tclose_f(dtype, status)
      end if
      call h5dclose_f(dset, status)
   end subroutine h5_dset_shape

   subroutine h5_dset_rows(loc, name, rows, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(out) :: rows
      integer, intent(out) :: ierr
      integer(hid_t) :: dset, space
      integer(hsize_t) :: dims(2), maxdims(2)
      integer :: rank
      rows = 0
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dget_space_f(dset, space, ierr)
      call h5sget_simple_extent_ndims_f(space, rank, ierr)
      call h5sget_simple_extent_dims_f(space, dims(1:rank), maxdims(1:rank), ierr)
      if (ierr >= 0) then
         rows = int(dims(rank))
         ierr = 0
      end if
      call h5sclose_f(space, ierr)
      call h5dclose_f(dset, ierr)
   end subroutine h5_dset_rows

   subroutine dset_read_real1(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(dp), intent(out) :: values(:)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dread_f(dset, H5T_NATIVE_DOUBLE, values, dims, ierr)
      call h5dclose_f(dset, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine dset_read_real1

   !> into single precision (a 64-bit dataset is rounded by the library)
   subroutine dset_read_real1_sp(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(sp), intent(out) :: values(:)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dread_f(dset, H5T_NATIVE_REAL, values, dims, ierr)
      call h5dclose_f(dset, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine dset_read_real1_sp

   subroutine dset_read_real2(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      real(dp), intent(out) :: values(:, :)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: dset
      integer(hsize_t) :: dims(2)
      dims = shape(values, kind=hsize_t)
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dread_f(dset, H5T_NATIVE_DOUBLE, values, dims, ierr)
      call h5dclose_f(dset, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine dset_read_real2

   subroutine dset_read_int8(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer(i8), intent(out), target :: values(:)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: dset, dtype
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      dtype = h5kind_to_type(i8, H5_INTEGER_KIND)
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dread_f(dset, dtype, values, dims, ierr)
      call h5dclose_f(dset, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine dset_read_int8

   subroutine dset_read_int4(loc, name, values, ierr)
      integer(hid_t), intent(in) :: loc
      character(len=*), intent(in) :: name
      integer, intent(out) :: values(:)
      integer, intent(out) :: ierr
      integer :: close_status
      integer(hid_t) :: dset
      integer(hsize_t) :: dims(1)
      dims(1) = size(values)
      call h5dopen_f(loc, name, dset, ierr)
      if (ierr /= 0) return
      call h5dread_f(dset, H5T_NATIVE_INTEGER, values, dims, ierr)
      call h5dclose_f(dset, close_status)
      if (ierr == 0) ierr = close_status
   end subroutine dset_read_int4

end module io_hdf5
